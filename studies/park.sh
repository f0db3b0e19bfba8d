#!/usr/bin/env bash
# At a session's end: exports every sweep store under OUT_ROOT whose study has not
# committed its finished results yet into STUDY_FOLDER/partial/NAME.jsonl (replacing an
# older one), to commit; `resume.sh` reads them back on the next machine. A store may be
# exported while its sweep runs (SQLite readers see whole episodes only).
# Usage: bash studies/park.sh OUT_ROOT STUDY_FOLDER
set -euo pipefail
root=${1:?usage: park.sh OUT_ROOT STUDY_FOLDER}
study=${2:?usage: park.sh OUT_ROOT STUDY_FOLDER}
mkdir -p "$study/partial"
shopt -s nullglob
for store in "$root"/*/episodes.sqlite; do
  name=$(basename "$(dirname "$store")")
  if [ -e "$study/results/$name/episodes.jsonl" ]; then
    continue  # Finished and committed.
  fi
  debris-suite export "$root/$name" --out "$study/partial/$name.jsonl" --force
done
