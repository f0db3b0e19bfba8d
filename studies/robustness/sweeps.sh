#!/usr/bin/env bash
# The robustness study's sweeps (issue 37), the realistic level first (`studies/sweep.sh`).
# Usage: bash studies/robustness/sweeps.sh OUT_ROOT [THREADS]. Copy each finished folder
# into studies/robustness/results/NAME and commit it.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
p=$here/protocols
exec bash "$here/../sweep.sh" "${1:?usage: sweeps.sh OUT_ROOT [THREADS]}" "${2:-2}" \
    "$p/sources_improved_x1.toml" "$p/fault_stuck_off_improved.toml" \
    "$p/fault_stuck_off_paper.toml" "$p/sources_paper_x1.toml" \
    "$p/tumbling_realistic_improved.toml" "$p/tumbling_realistic_paper.toml" \
    "$p/sources_improved_x0p5.toml" "$p/sources_improved_x2.toml" \
    "$p/sources_improved_x4.toml" "$p/sources_paper_x0p5.toml" \
    "$p/sources_paper_x2.toml" "$p/sources_paper_x4.toml"
