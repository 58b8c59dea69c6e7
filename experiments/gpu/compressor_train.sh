#!/usr/bin/env bash
# Terrain-compressor retraining on the GPU machine (repo root, after staging), meant to run in the background of a
# training segment (`(setsid nohup bash experiments/gpu/compressor_train.sh 32 48 > ~/comp.log 2>&1 &)`): a dataset
# of SAMPLES pairs (default 128000) in COMP_DATA (default ~/data/comp), then one 1x1-stem UNet per width given
# (default 32 48) trained side by side for EPOCHS (default 60); each checkpoint path is appended to ~/comp_ckpt and
# copied to ~/compout, where finish.sh evaluates them on the idle GPU. DATASET_ONLY=1 stops after the dataset (a
# later run skips its finished shards and trains).
set -o pipefail
mkdir -p ~/compout
DATA=${COMP_DATA:-$HOME/data/comp}
python -m quadwarp compressor dataset --out "$DATA" --samples "${SAMPLES:-128000}" --robots-per-terrain 64 --frames 20 \
  --points 4000 --device cuda --seed 0 2>&1 | tail -3
[ "${DATASET_ONLY:-0}" = 1 ] && exit 0
for W in "${@:-32 48}"; do
  for w in $W; do
    ( python -m quadwarp compressor train --data "$DATA" --stem 1x1 --width "$w" --epochs "${EPOCHS:-60}" \
        --device cuda --out ~/runs/comp_1x1_w"$w" > ~/train_comp_w"$w".log 2>&1
      CKPT=$(tail -1 ~/train_comp_w"$w".log | python -c 'import json,sys; print(json.load(sys.stdin)["checkpoint"])')
      echo "$CKPT" >> ~/comp_ckpt
      cp "$CKPT" ~/compout/compressor_1x1_w"$w".pt
      cp "$(dirname "$CKPT")/metrics.csv" ~/compout/metrics_compressor_1x1_w"$w".csv ) &
  done
done
wait
