#!/usr/bin/env bash
# GPU check + benchmark of the locomotion env at 4096 robots (run on the GPU machine after staging, from the repo
# root): the CUDA-graph step against the eager step (tests/test_env_graphs.py; graphs stay on for the later
# scripts only if it passes), then `quadwarp bench env`. BENCH_EAGER=1 adds the eager step as a baseline, PPO=1 the
# PPO update breakdown (kernels/bench_ppo_update.py), PROFILE=1
# the stage profile. Results go to $OUT.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
python -m pytest -q -p no:cacheprovider tests/test_env_graphs.py 2>&1 | grep -v "linesearch\|warn_overflow" \
  | grep -E "^E |passed|failed|Error" | head -40 | tee "$OUT/test_env_graphs.txt"
grep -q "passed" "$OUT/test_env_graphs.txt" && ! grep -q "failed\|rror" "$OUT/test_env_graphs.txt" && touch ~/graph_ok
G=$([ -f ~/graph_ok ] && echo true || echo false)
echo "env.cuda_graph=$G"
python -m quadwarp bench env --device cuda --num-envs 4096 env.cuda_graph=$G 2>&1 | grep '^{' \
  | tee "$OUT/bench_env_4096.jsonl"
if [ "${BENCH_EAGER:-0}" = 1 ]; then
  python -m quadwarp bench env --device cuda --num-envs 4096 --iterations 1 env.cuda_graph=false 2>&1 | grep '^{' \
    | tee "$OUT/bench_env_4096_eager.jsonl"
fi
if [ "${PROFILE:-0}" = 1 ]; then
  timeout 150 python -m quadwarp profile configs/locomotion/walk.yaml --device cuda --num-envs 4096 --steps 30 \
    env.cuda_graph=$G 2>&1 | tail -25 | tee "$OUT/profile_4096.txt"
fi
if [ "${PPO:-0}" = 1 ]; then  # where the PPO update's time goes (the training mark's bottleneck)
  for V in ppo.tf32=true ppo.model.map_bf16=true ppo.model.use_map=false; do
    python kernels/bench_ppo_update.py --num-envs 4096 --device cuda env.cuda_graph=$G $V 2>&1 | grep '^{' \
      | tee -a "$OUT/bench_ppo_update_4096.jsonl"
  done
fi
