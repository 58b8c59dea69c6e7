#!/usr/bin/env bash
# One training segment on the GPU machine (repo root, after staging) of SKILL (default walk: configs/locomotion/
# $SKILL.yaml): a new run under ~/runs/$SKILL the first time (INIT=PATH: starting from that policy, ppo.init_from),
# else --resume of the newest one; $1 = seconds from now by which training ends, building the env and compiling
# kernels included (default 500: `quadwarp train --stop-at`), further arguments are config overrides.
# Brings the run's metrics.csv, config.yaml, segments.jsonl, checkpoints/policy.pt and latest.pt home as
# $OUT/$SKILL.tar (one file a skill: $OUT holds 8; `bring_home.sh` puts it into .gpu/resume), and the policies of
# this segment's checkpoints every SNAPSHOT_EVERY iterations (default 100; 0: none) as $OUT/${SKILL}_snapshots.tar
# (~2.2 MB each: a 9-minute segment's ~500 iterations make ~11 MB; one file from $OUT may hold 16 MiB, all of them
# 64 MiB in 8 files). Side by side, where three skills' tars, snapshots and logs would pass that, snapshots off:
#   for S in crawl climb leap; do SNAPSHOT_EVERY=0 SKILL=$S bash experiments/gpu/train_segment.sh 400 & done; wait
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
SKILL=${SKILL:-walk}
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
HFIELD="height field collision overflow\|decrease the number of hfield rows"
# RUN_FROM: a run folder carried from home (config.yaml, metrics.csv, checkpoints/latest.pt from an earlier tar) to
# continue on a fresh machine
if [ -n "${RUN_FROM:-}" ] && [ ! -d ~/runs/$SKILL/"$(basename "$RUN_FROM")" ]; then
  mkdir -p ~/runs/$SKILL && cp -r "$RUN_FROM" ~/runs/$SKILL/ && touch ~/runs/$SKILL/"$(basename "$RUN_FROM")"
fi
# NEW_RUN=1: a new run even where one exists (a stage: INIT=$(ls -td ~/runs/climb/*/ | head -1)checkpoints/policy.pt
# NEW_RUN=1 starts a hard-dynamics run from the soft-dynamics run before it); later segments resume the newest
RUN=$([ -n "${NEW_RUN:-}" ] || ls -td ~/runs/$SKILL/*/ 2>/dev/null | head -1)
# a specialist's new run starts from its kept policy (checkpoints/$SKILL/policy.pt: quadwarp.learn.keep), else from
# the walking policy; INIT= (empty) starts from random weights, as walk does
if [ -z "${INIT+set}" ] && [ "$SKILL" != walk ]; then
  INIT=$PWD/checkpoints/$SKILL/policy.pt; [ -f "$INIT" ] || INIT=$PWD/checkpoints/walk/policy.pt
fi
if [ -n "$RUN" ]; then RES="--resume $RUN"; else RES="${INIT:+ppo.init_from=$INIT}"; fi
touch ~/seg_start_$SKILL  # the checkpoints newer than this are the segment's own (snapshots below)
python -m quadwarp train configs/locomotion/$SKILL.yaml --num-envs "${NUM_ENVS:-4096}" --device cuda:0 \
  --stop-at $(( $(date +%s) + ${1:-500} )) $RES ppo.run_root=$HOME/runs ppo.log_interval=10 env.cuda_graph=$G ppo.cuda_graph=$PG \
  "${@:2}" 2>&1 | grep -v "^Module\|took .* ms\|linesearch\|warn_overflow" | tee ~/train_$SKILL.log |
  grep -v "$HFIELD" | tail -40 | sed "s/^/[$SKILL] /"
# the CUDA-graph fallback notices (env stages, PPO update) and the run-folder line (with the env and trainer build
# seconds) come before the last 40 lines: repeat them
grep "^quadwarp: \|^\[ppo\] the update cannot\|^run folder: " ~/train_$SKILL.log | sort -u | sed "s/^/[$SKILL] /"
# MuJoCo Warp's notice of a height-field pair past its 50 prisms (one per pair and step, two lines; the terrain at a
# 0.05 m sample gives hundreds a segment) is counted, not shown in the last 40 lines; the full log keeps them
echo "[$SKILL] height-field overflow notices: $(grep -c "height field collision overflow" ~/train_$SKILL.log)"
RUN=$(ls -td ~/runs/$SKILL/*/ | head -1)
# latest.pt (networks, optimizer, RNG; ~7 MB) comes home too: a machine taken back loses nothing but the segment
mkdir -p ~/seg/$SKILL && cp "$RUN/metrics.csv" "$RUN/config.yaml" "$RUN/checkpoints/policy.pt" \
  "$RUN/checkpoints/latest.pt" ~/seg/$SKILL/ || exit 1
cp "$RUN/segments.jsonl" ~/seg/$SKILL/ 2>/dev/null  # none if the segment ended before its first iteration
basename "$RUN" > ~/seg/$SKILL/RUN  # the run folder's name, for experiments/gpu/bring_home.sh
tar -C ~/seg -cf "$OUT/$SKILL.tar" $SKILL && echo "[$SKILL] run: $RUN"
# policy_<it>.pt of the segment's model_<it>.pt: along one run the skill comes and goes, so each is evaluated at home
if [ "${SNAPSHOT_EVERY:-100}" != 0 ]; then
  rm -rf ~/snap/$SKILL && mkdir -p ~/snap/$SKILL && basename "$RUN" > ~/snap/$SKILL/RUN
  find "$RUN/checkpoints" -name 'model_*.pt' -newer ~/seg_start_$SKILL -print0 |
    xargs -0 -r python -m quadwarp.learn.snapshots --every "${SNAPSHOT_EVERY:-100}" --out ~/snap/$SKILL/snapshots |
    sed "s/^/[$SKILL] snapshots: /"
  if [ -n "$(ls ~/snap/$SKILL/snapshots 2>/dev/null)" ]; then tar -C ~/snap -cf "$OUT/${SKILL}_snapshots.tar" $SKILL; fi
fi
