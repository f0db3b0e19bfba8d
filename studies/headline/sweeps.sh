#!/usr/bin/env bash
# The headline's live sweeps (issue 36), in the order they are wanted (`studies/sweep.sh`).
# Usage: bash studies/headline/sweeps.sh OUT_ROOT [THREADS]. Copy each finished folder into
# studies/headline/results/NAME (R3: studies/tumbling/results/) and commit it.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
exec bash "$here/../sweep.sh" "${1:?usage: sweeps.sh OUT_ROOT [THREADS]}" "${2:-2}" \
    "$here/protocols/static_sphere_paper.toml" \
    "$here/protocols/static_sphere_paper_r1.toml" \
    "$here/protocols/static_sphere_improved.toml" \
    "$here/protocols/tumbling_paper.toml" \
    "$here/protocols/tumbling_improved.toml" \
    "$here/protocols/static_sphere_10m_paper.toml" \
    "$here/protocols/static_sphere_10m_improved.toml" \
    "$here/../tumbling/protocols/tumbling_paper_r3.toml"
