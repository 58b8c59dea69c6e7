#!/usr/bin/env bash
# One training segment of the walking policy on the GPU machine (repo root, after staging): a new run under
# ~/runs the first time, else --resume of the newest one; $1 = time budget [s] (default 500), further arguments are
# config overrides (e.g. ppo.init_from=PATH for a new run). Copies the run's
# metrics.csv, config.yaml and checkpoints/policy.pt to $OUT.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
G=$([ -f ~/graph_ok ] && echo true || echo false)
RUN=$(ls -td ~/runs/walk/*/ 2>/dev/null | head -1)
if [ -n "$RUN" ]; then RES="--resume $RUN"; else RES=""; fi
python -m quadwarp train configs/locomotion/walk.yaml --num-envs 4096 --device cuda:0 --time-budget "${1:-500}" \
  $RES ppo.run_root=$HOME/runs ppo.log_interval=10 env.cuda_graph=$G "${@:2}" 2>&1 | grep -v "^Module\|took .* ms\|linesearch\|warn_overflow" | tail -40
RUN=$(ls -td ~/runs/walk/*/ | head -1)
cp "$RUN/metrics.csv" "$RUN/config.yaml" "$RUN/checkpoints/policy.pt" "$OUT/" && echo "run: $RUN"
