#!/usr/bin/env bash
# Evaluate the newest walking run on the GPU machine: `quadwarp play` (256 robots, 1000 steps, no randomization)
# and the learning curve, into $OUT.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
RUN=$(ls -td ~/runs/walk/*/ | head -1)
python -m quadwarp play "$RUN" --num-envs 256 --steps 1000 --device cuda:0 2>&1 | grep -v "^Module\|took .* ms" \
  | tail -30 | tee "$OUT/play_walk.json"
python -m quadwarp curves "$RUN" --out "$OUT/walk_learning_curve.png" 2>&1 | tail -2
