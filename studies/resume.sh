#!/usr/bin/env bash
# Seeds a fresh machine's sweep stores from what a study committed, so `sweep.sh` resumes
# where the last session stopped: every results/NAME/episodes.jsonl (finished) and
# partial/NAME.jsonl (a sweep cut short, exported at the session's end) is imported into
# OUT_ROOT/NAME, unless that store exists already. Run it with the package of the commit
# the sweep runs from (PYTHONPATH=THAT_CHECKOUT), whose import gives the store the
# parameters that commit's `evaluate` expects.
# Usage: bash studies/resume.sh OUT_ROOT STUDY_FOLDER
set -euo pipefail
root=${1:?usage: resume.sh OUT_ROOT STUDY_FOLDER}
study=${2:?usage: resume.sh OUT_ROOT STUDY_FOLDER}
shopt -s nullglob
for source in "$study"/results/*/episodes.jsonl "$study"/partial/*.jsonl; do
  case "$source" in
    */partial/*) name=$(basename "$source" .jsonl) ;;
    *) name=$(basename "$(dirname "$source")") ;;
  esac
  if [ -e "$root/$name/episodes.sqlite" ]; then
    echo "resume.sh: $root/$name holds a store already; left as it is"
    continue
  fi
  mkdir -p "$root/$name"
  debris-suite import "$root/$name" --from "$source"
done
