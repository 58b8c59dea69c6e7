#!/usr/bin/env bash
# Terrain-compressor retraining on the GPU machine (repo root, after staging), meant to run in the background of a
# training segment (`(setsid nohup bash experiments/gpu/compressor_train.sh 32 48 > ~/comp.log 2>&1 &)`): a dataset
# of SAMPLES pairs (default 128000) in COMP_DATA (default ~/data/comp), then one 1x1-stem UNet per width given
# (WIDTH[:BATCH[:EPOCHS]], default 32 48) trained side by side for EPOCHS (default 60); each checkpoint path is appended to ~/comp_ckpt and
# copied to ~/compout, where finish.sh evaluates them on the idle GPU. DATASET_ONLY=1 stops after the dataset (a
# later run skips its finished shards and trains).
set -o pipefail
mkdir -p ~/compout
DATA=${COMP_DATA:-$HOME/data/comp}
# a finished dataset (its manifest is written last), e.g. one carried from home, is used as it is
[ -f "$DATA/manifest.json" ] || python -m quadwarp compressor dataset --out "$DATA" --samples "${SAMPLES:-128000}" \
  --robots-per-terrain 64 --frames 20 --points 4000 --device cuda --seed 0 2>&1 | tail -3
[ "${DATASET_ONLY:-0}" = 1 ] && exit 0
# each argument: WIDTH[:BATCH[:EPOCHS]] (batch default 256, epochs default EPOCHS); all train side by side
for SPEC in "${@:-32 48}"; do
  IFS=: read -r w b e <<< "$SPEC"; b=${b:-256}; e=${e:-${EPOCHS:-60}}; N=comp_1x1_w${w}_b${b}_e${e}
  ( python -m quadwarp compressor train --data "$DATA" --stem 1x1 --width "$w" --batch-size "$b" --epochs "$e" \
      --device cuda --out ~/runs/$N > ~/train_$N.log 2>&1
    CKPT=$(tail -1 ~/train_$N.log | python -c 'import json,sys; print(json.load(sys.stdin)["checkpoint"])')
    echo "$CKPT" >> ~/comp_ckpt
    cp "$CKPT" ~/compout/$N.pt
    cp "$(dirname "$CKPT")/metrics.csv" ~/compout/metrics_$N.csv ) &
done
wait
