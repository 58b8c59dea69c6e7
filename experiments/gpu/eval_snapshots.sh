#!/usr/bin/env bash
# On this machine (repo root), after bring_home.sh: evaluate every policy of a run that came home (its snapshots,
# RUN/snapshots/policy_<it>.pt, and its newest, checkpoints/policy.pt), JOBS (2) at a time with one torch thread
# each, all on the same lanes, and print the successes per iteration and parameter as a Markdown table (also
# RUN/snapshots/eval.md, and the success rates against the iteration as RUN/snapshots/eval.png:
# quadwarp.eval.snapshots). A policy already evaluated with the same arguments is not run again.
#   PYTHON=.venv/bin/python bash experiments/gpu/eval_snapshots.sh .gpu/resume/climb/RUN [eval skills arguments]
# The arguments after RUN go to `quadwarp eval skills` (default: --skill climb --params 0.30 0.35 0.40 0.45); keep
# the best with `python -m quadwarp.learn.keep RUN checkpoints/SKILL --policy RUN/snapshots/policy_<it>.pt`.
# TAG=NAME puts a second set of evaluations (other arguments: TAG=boxes ... --block-boxes) and its table and plot in
# RUN/snapshots/NAME/ beside the first, instead of replacing it (each policy runs with the run's config.yaml).
set -eu
RUN=${1:?usage: eval_snapshots.sh RUN_FOLDER [eval skills arguments]}
shift
[ -d "$RUN/snapshots" ] || { echo "eval_snapshots: no $RUN/snapshots (bring_home.sh puts them there)" >&2; exit 1; }
[ $# -gt 0 ] || set -- --skill climb --params 0.30 0.35 0.40 0.45
PY=${PYTHON:-python}
ARGS="--trials ${TRIALS:-100} $*"
SET=$RUN/snapshots${TAG:+/$TAG}  # this set's eval_<it>/ folders, eval.md and eval.png
mkdir -p "$SET"
one() {  # FILE NAME [eval skills arguments]
  local F=$1 E=$SET/eval_$2; shift 2
  if OMP_NUM_THREADS=1 "$PY" -m quadwarp eval skills "$F" --trials "${TRIALS:-100}" --device cpu --out "$E" "$@" \
    > "$E.log" 2>&1; then echo "$ARGS" > "$E/args"; echo "eval_snapshots: $F done"
  else echo "eval_snapshots: $F failed, see $E.log" >&2; fi
}
SEEN=
for F in "$RUN"/snapshots/policy_*.pt "$RUN"/checkpoints/policy.pt; do
  [ -f "$F" ] || continue
  IT=$("$PY" -c 'import sys, torch; print(torch.load(sys.argv[1], "cpu", weights_only=True)["iteration"])' "$F")
  case " $SEEN " in *" $IT "*) continue ;; esac  # policy.pt at a snapshot's iteration is that snapshot
  SEEN="$SEEN $IT"
  [ "$(cat "$SET/eval_$IT/args" 2>/dev/null)" = "$ARGS" ] && continue
  one "$F" "$IT" "$@" &
  while [ "$(jobs -rp | wc -l)" -ge "${JOBS:-2}" ]; do wait -n; done
done
wait
"$PY" -m quadwarp.eval.snapshots "$SET" "$ARGS"  # eval.md and eval.png
