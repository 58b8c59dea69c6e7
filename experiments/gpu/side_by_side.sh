#!/usr/bin/env bash
# Ours and rsl_rl 5.x on one GPU at the same time, per seed (repo root, after staging; carry .gpu/extra for
# rsl_rl's GitPython): for each SEED argument, `compare_rsl_rl.py --learners rsl_rl` and `--learners ours` run as
# two processes side by side (ppo.seed=env.seed=SEED, COMPARE_STEPS env-steps, COMPARE_ENVS robots; COMPARE_ARGS:
# more overrides for ours, e.g. ppo.timeout_bootstrap=next). Their env-steps/s say nothing (they share the GPU);
# their curves do. Everything but checkpoints comes back as $OUT/side_by_side$TAG.tar
# (seed<S>$TAG/{ours,rsl_rl}/{ours,rsl_rl}/{curve.csv,eval.json,runtime.json}, summaries, plots); at home join each
# seed: `python experiments/join_compare.py seedS/ours seedS/rsl_rl --out DIR` (the summary's "runtime" then tells
# each learner's torch, rsl-rl-lib and card).
#   COMPARE_ARGS=ppo.timeout_bootstrap=next bash experiments/gpu/side_by_side.sh 3 4
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
[ -d .gpu/extra ] && export PYTHONPATH=${PYTHONPATH:+$PYTHONPATH:}$PWD/.gpu/extra
mkdir -p ~/sbs
for S in "$@"; do
  W=~/sbs/seed$S${TAG:-}; rm -rf $W
  for L in rsl_rl ours; do
    EXTRA=$([ $L = ours ] && echo "${COMPARE_ARGS:-}")
    mkdir -p $W/$L
    (timeout "${COMPARE_TIMEOUT:-540}" python experiments/compare_rsl_rl.py --config configs/locomotion/walk.yaml \
      --env-steps "${COMPARE_STEPS:-2e7}" --num-envs "${COMPARE_ENVS:-4096}" --device cuda:0 --out $W/$L \
      --learners $L env.cuda_graph=$G ppo.cuda_graph=$PG ppo.seed=$S env.seed=$S $EXTRA > $W/$L/log.txt 2>&1
     echo "[seed$S${TAG:-} $L] exit $?"; grep -v "^Module\|took .* ms" $W/$L/log.txt | tail -3) &
  done
done
wait
(cd ~/sbs && find . -name "*.csv" -o -name "*.json" -o -name "*.png" -o -name "*.yaml" -o -name "log.txt" \
  | tar -cf "$OUT/side_by_side${TAG:-}.tar" -T -)
