#!/usr/bin/env bash
# GPU check + benchmark of the locomotion env at 4096 robots (run on the GPU machine after staging, from the repo
# root): the CUDA-graph env step and PPO update against their eager versions (tests/test_env_graphs.py,
# tests/test_ppo_graph.py; each graph stays on for the later scripts only if its test passes), then
# `quadwarp bench env` (BENCH=0: the checks alone). BENCH_EAGER=1 adds the eager env step and update as a
# baseline, PPO=1 the PPO update breakdown (kernels/bench_ppo_update.py), PROFILE=1 the stage profile. Results go
# to $OUT.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
# graph checks: each path stays on for the later scripts only if its test passes (~/graph_ok, ~/ppo_graph_ok)
for T in env_graphs:graph_ok ppo_graph:ppo_graph_ok; do
  python -m pytest -q -p no:cacheprovider tests/test_"${T%%:*}".py 2>&1 | grep -v "linesearch\|warn_overflow" \
    | grep -E "^E |passed|failed|Error" | head -40 | tee "$OUT/test_${T%%:*}.txt"
  grep -q "passed" "$OUT/test_${T%%:*}.txt" && ! grep -q "failed\|rror" "$OUT/test_${T%%:*}.txt" && touch ~/"${T##*:}"
done
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
echo "env.cuda_graph=$G ppo.cuda_graph=$PG"
[ "${BENCH:-1}" = 1 ] || exit 0  # BENCH=0: the graph checks alone
# timings want the GPU to themselves: wait for a background dataset job (compressor_train.sh) to finish
timeout 240 bash -c 'while pgrep -f "quadwarp compressor dataset" > /dev/null; do sleep 3; done'
python -m quadwarp bench env --device cuda --num-envs 4096 env.cuda_graph=$G ppo.cuda_graph=$PG 2>&1 | grep '^{' \
  | tee "$OUT/bench_env_4096.jsonl"
if [ "${BENCH_EAGER:-0}" = 1 ]; then
  python -m quadwarp bench env --device cuda --num-envs 4096 --iterations 2 env.cuda_graph=false ppo.cuda_graph=false 2>&1 | grep '^{' \
    | tee "$OUT/bench_env_4096_eager.jsonl"
fi
if [ "${PROFILE:-0}" = 1 ]; then
  timeout 150 python -m quadwarp profile configs/locomotion/walk.yaml --device cuda --num-envs 4096 --steps 30 \
    env.cuda_graph=$G 2>&1 | tail -25 | tee "$OUT/profile_4096.txt"
fi
if [ "${PPO:-0}" = 1 ]; then  # where the PPO update's time goes (the training mark's bottleneck)
  for V in ppo.cuda_graph=false ppo.cuda_graph=true "ppo.cuda_graph=true ppo.model.map_bf16=true"; do
    python kernels/bench_ppo_update.py --num-envs 4096 --device cuda env.cuda_graph=$G $V 2>&1 | grep '^{' \
      | tee -a "$OUT/bench_ppo_update_4096.jsonl"
  done
fi
