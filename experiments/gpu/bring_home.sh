#!/usr/bin/env bash
# On this machine (repo root), after a GPU call of train_segment.sh: put each SKILL.tar it brought back into its run
# folder under .gpu/resume/SKILL/RUN/ (config.yaml, metrics.csv, segments.jsonl, checkpoints/{latest,policy}.pt), so
# the next call can carry that folder as RUN_FROM and `quadwarp eval rows / eval skills` can read it; a
# SKILL_snapshots.tar puts its policy_<it>.pt into RUN/snapshots/ (evaluate them: experiments/gpu/eval_snapshots.sh).
#   bash experiments/gpu/bring_home.sh /work/.device/5/*.tar
# A tar from before train_segment.sh wrote its RUN file needs RUN=<run folder name> (one tar at a time).
set -eu
put() { [ ! -f "$1" ] || { cp "$1" "$2.tmp" && mv "$2.tmp" "$2"; }; }  # SRC DEST: replaced whole, if SRC exists
[ $# -gt 0 ] || { echo "usage: bring_home.sh SKILL.tar [...]" >&2; exit 2; }
for T in "$@"; do
  [ -f "$T" ] || { echo "bring_home: no such tar: $T" >&2; exit 1; }
  TMP=$(mktemp -d)
  tar -C "$TMP" -xf "$T"
  SKILL=$(ls "$TMP")
  [ "$(echo "$SKILL" | wc -l)" -eq 1 ] || { echo "bring_home: $T holds more than one skill folder" >&2; exit 1; }
  NAME=${RUN:-$(cat "$TMP/$SKILL/RUN" 2>/dev/null || true)}
  [ -n "$NAME" ] || { echo "bring_home: $T has no RUN file: pass RUN=<run folder name>" >&2; exit 1; }
  D=.gpu/resume/$SKILL/$NAME
  mkdir -p "$D/checkpoints"
  for F in latest.pt policy.pt; do put "$TMP/$SKILL/$F" "$D/checkpoints/$F"; done
  for F in metrics.csv config.yaml segments.jsonl; do put "$TMP/$SKILL/$F" "$D/$F"; done
  if [ -d "$TMP/$SKILL/snapshots" ]; then
    mkdir -p "$D/snapshots"
    for F in "$TMP/$SKILL"/snapshots/*.pt; do put "$F" "$D/snapshots/$(basename "$F")"; done
    echo "$D/snapshots: $(ls "$TMP/$SKILL/snapshots" | tr '\n' ' ')"
  fi
  rm -rf "$TMP"
  [ ! -f "$D/metrics.csv" ] || echo "$D: iteration $(tail -1 "$D/metrics.csv" | cut -d, -f1)"
done
