#!/usr/bin/env bash
# Last call of a GPU session (repo root, after staging), into $OUT, most needed first: evaluate the compressors a
# background job of an earlier call trained (compressor_train.sh), run the rsl_rl comparison (COMPARE_STEPS
# env-steps per learner at COMPARE_ENVS robots), play the newest walking run (PLAY=0: skip), and bring the Warp
# kernel cache home (CACHE=0: skip). COMP=0 skips the compressors. COMPARE_ARGS: more overrides for the comparison
# (e.g. "ppo.seed=1 env.seed=1").
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
G=$([ -f ~/graph_ok ] && echo true || echo false)
PG=$([ -f ~/ppo_graph_ok ] && echo true || echo false)
# compressors: ~/comp_ckpt lists them (COMP_CODE: the checkout they were trained with); each is evaluated as is
# ("plain"; COMP_PLAIN=0: not) and, with COMP_EVAL_ARGS (e.g. --precision bf16 --pad-channels 8 --compile), again
# ("fast"); everything of theirs comes back as one compressor.tar
[ "${COMP:-1}" = 1 ] && timeout "${COMP_WAIT:-120}" bash -c \
  'while pgrep -f "quadwarp compressor (dataset|train)" > /dev/null; do sleep 5; done'
if [ "${COMP:-1}" = 1 ] && [ -f ~/comp_ckpt ]; then
  while read -r CKPT; do
    NAME=$(echo "$CKPT" | grep -o "comp_[a-z0-9_]*" | head -1)
    for V in $([ "${COMP_PLAIN:-1}" = 1 ] && echo plain) ${COMP_EVAL_ARGS:+fast}; do
      A=$([ "$V" = fast ] && echo "$COMP_EVAL_ARGS")
      (cd "${COMP_CODE:-.}" && PYTHONPATH=$PWD:$PYTHONPATH timeout 240 python -m quadwarp compressor eval "$CKPT" \
         --data "${COMP_DATA:-$HOME/data/comp}" --device cuda $A < /dev/null > ~/compout/eval_${NAME}_$V.json 2>&1)
      echo "$NAME $V"; tail -c 1200 ~/compout/eval_${NAME}_$V.json
    done
  done < ~/comp_ckpt
fi
[ "${COMP:-1}" = 1 ] && [ -d ~/compout ] && tar -C ~/compout -cf "$OUT/compressor.tar" .
if [ "${COMPARE_STEPS:-0}" != 0 ]; then
  # rsl_rl's logger imports GitPython (git, gitdb, smmap: pure Python), which the payload lacks; carry them as
  # .gpu/extra (cp -r <home venv>/lib/python3*/site-packages/{git,gitdb,smmap} .gpu/extra) in this call
  [ -d .gpu/extra ] && export PYTHONPATH=$PYTHONPATH:$PWD/.gpu/extra
  rm -rf ~/compare
  timeout "${COMPARE_TIMEOUT:-300}" python experiments/compare_rsl_rl.py --config configs/locomotion/walk.yaml \
    --env-steps "$COMPARE_STEPS" --num-envs "${COMPARE_ENVS:-1024}" --device cuda:0 --out ~/compare \
    env.cuda_graph=$G ppo.cuda_graph=$PG ${COMPARE_ARGS:-} 2>&1 | grep -v "^Module\|took .* ms" | tail -40
  cp ~/compare/ours/curve.csv "$OUT/compare_ours_curve.csv"; cp ~/compare/rsl_rl/curve.csv "$OUT/compare_rsl_rl_curve.csv"
  cp ~/compare/summary.json "$OUT/compare_summary.json" 2>/dev/null
  cp ~/compare/compare_rsl_rl.png "$OUT/" 2>/dev/null
fi
if [ "${PLAY:-1}" = 1 ]; then
  RUN=$(ls -td ~/runs/walk/*/ | head -1)
  python -m quadwarp play "$RUN" --num-envs 256 --steps 1000 --device cuda:0 env.cuda_graph=$G 2>&1 \
    | grep -v "^Module\|took .* ms" | tail -30 | tee "$OUT/play_walk.json"
fi
[ "${CACHE:-1}" = 1 ] && tar -C ~/.cache/warp -cf - . | xz -3 > "$OUT/warp-cache.tar.xz"
ls -la "$OUT"
