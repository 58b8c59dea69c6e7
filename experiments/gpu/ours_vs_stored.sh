#!/usr/bin/env bash
# Ours alone against rsl_rl curves stored in experiments/results (repo root, after staging): for each "SEED:DIR"
# argument, `compare_rsl_rl.py --learners ours` with ppo.seed=env.seed=SEED and DIR's rsl_rl_curve.csv as the
# rsl_rl side (same config, robots and env-steps as when DIR was made: COMPARE_STEPS, COMPARE_ENVS). COMPARE_ARGS:
# more overrides for ours. Everything comes back as $OUT/ours_vs_stored$TAG.tar (seed<S>$TAG/{ours/curve.csv,
# summary.json,compare_rsl_rl.png}, no checkpoints); TAG (default empty) keeps runs side by side apart.
# DIR's rsl_rl_eval.json, where it has one, is rsl_rl's final evaluation (the summary then compares both; runs made
# before the evaluation existed have none, and only ours is evaluated).
#   bash experiments/gpu/ours_vs_stored.sh 0:experiments/results/compare_rsl_rl_h100_4096 \
#     1:experiments/results/compare_rsl_rl_h100_4096_clip_per_network_seed1
#   COMPARE_ARGS="ppo.shuffle_each_epoch=true" bash experiments/gpu/ours_vs_stored.sh 2:...   (one setting back)
#   (TAG=_a COMPARE_ARGS=... bash experiments/gpu/ours_vs_stored.sh 0:... & TAG=_b ... & wait)   (two on one GPU)
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
mkdir -p ~/ovs  # earlier calls' seeds stay (a seed run again starts over) and come back too
for SD in "$@"; do
  S=${SD%%:*}; D=${SD#*:}; W=~/ovs/seed$S${TAG:-}
  rm -rf $W && mkdir -p $W/rsl_rl && cp "$D/rsl_rl_curve.csv" $W/rsl_rl/curve.csv
  [ -f "$D/rsl_rl_eval.json" ] && cp "$D/rsl_rl_eval.json" $W/rsl_rl/eval.json
  timeout "${COMPARE_TIMEOUT:-300}" python experiments/compare_rsl_rl.py --config configs/locomotion/walk.yaml \
    --env-steps "${COMPARE_STEPS:-2e7}" --num-envs "${COMPARE_ENVS:-4096}" --device cuda:0 --out $W \
    --learners ours env.cuda_graph=$G ppo.cuda_graph=$PG ppo.seed=$S env.seed=$S ${COMPARE_ARGS:-} 2>&1 \
    | grep -v "^Module\|took .* ms" | tail -6 | sed "s/^/[seed$S${TAG:-}] /"
done
# curves, summaries, evaluations, plots and configs only: with the run's checkpoints the tar passes $OUT's 16 MiB
(cd ~/ovs && find . -name "*.csv" -o -name "*.json" -o -name "*.png" -o -name "*.yaml" | tar -cf "$OUT/ours_vs_stored${TAG:-}.tar" -T -)
