#!/usr/bin/env bash
# One training segment of the walking policy on the GPU machine (repo root, after staging): a new run under
# ~/runs the first time, else --resume of the newest one; $1 = time budget [s] (default 500), further arguments are
# config overrides (e.g. ppo.init_from=PATH for a new run). Copies the run's
# metrics.csv, config.yaml, checkpoints/policy.pt and latest.pt to $OUT.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
# RUN_FROM: a run folder carried from home (config.yaml, metrics.csv, checkpoints/latest.pt from an earlier $OUT) to
# continue on a fresh machine
if [ -n "${RUN_FROM:-}" ] && [ ! -d ~/runs/walk/"$(basename "$RUN_FROM")" ]; then
  mkdir -p ~/runs/walk && cp -r "$RUN_FROM" ~/runs/walk/ && touch ~/runs/walk/"$(basename "$RUN_FROM")"
fi
RUN=$(ls -td ~/runs/walk/*/ 2>/dev/null | head -1)
if [ -n "$RUN" ]; then RES="--resume $RUN"; else RES=""; fi
python -m quadwarp train configs/locomotion/walk.yaml --num-envs 4096 --device cuda:0 --time-budget "${1:-500}" \
  $RES ppo.run_root=$HOME/runs ppo.log_interval=10 env.cuda_graph=$G ppo.cuda_graph=$PG "${@:2}" 2>&1 | grep -v "^Module\|took .* ms\|linesearch\|warn_overflow" | tail -40
RUN=$(ls -td ~/runs/walk/*/ | head -1)
# latest.pt (networks, optimizer, RNG; ~7 MB) comes home too: a machine taken back loses nothing but the segment
cp "$RUN/metrics.csv" "$RUN/config.yaml" "$RUN/checkpoints/policy.pt" "$RUN/checkpoints/latest.pt" "$OUT/" \
  && echo "run: $RUN"
