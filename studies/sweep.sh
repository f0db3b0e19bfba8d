#!/usr/bin/env bash
# Runs protocols one after the other from a clean checkout, each resumed where it stopped, so
# every record names the checkout's commit and `dirty: false`; each finished folder is
# exported (episodes.jsonl, summary.md, figures) under OUT_ROOT/NAME, to copy into the
# study's results/NAME and commit. A session that stops mid-sweep loses nothing: rerun the
# same line (on a fresh machine, `debris-suite import` a committed partial export first).
# Usage: bash studies/sweep.sh OUT_ROOT THREADS PROTOCOL...
set -euo pipefail
root=${1:?usage: sweep.sh OUT_ROOT THREADS PROTOCOL...}
threads=${2:?usage: sweep.sh OUT_ROOT THREADS PROTOCOL...}
shift 2
here=$(cd "$(dirname "$0")" && pwd)
if [ -n "$(git -C "$here" status --porcelain --untracked-files=no)" ]; then
  echo "sweep.sh: the checkout is dirty; run from a clean commit" >&2; exit 2
fi
for protocol in "$@"; do
  name=$(basename "$protocol" .toml)
  echo "$(date -u +%FT%TZ) start $name"
  debris-suite evaluate "$protocol" --out "$root/$name" --threads "$threads"
  rm -f "$root/$name/episodes.jsonl"  # The last export (the store is the truth): made anew.
  debris-suite export "$root/$name" --force
  debris-suite report "$root/$name"
  echo "$(date -u +%FT%TZ) done $name"
done
