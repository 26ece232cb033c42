#!/usr/bin/env bash
# The filter-step benchmark against NumPy: criterion (Rust), then the NumPy script on the
# matrices the Rust benchmark exported. The machine is shared and its speed drifts over
# seconds, so the three-box ratio is measured in ROUNDS (default 5) back-to-back pairs of
# Rust then NumPy, and the median of the pairs' ratios is the figure. NumPy goes into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-5}
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -c "import numpy" 2>/dev/null || .venv/bin/pip install -q numpy
cargo bench -p pqs-filter --bench filter_step -- "filter/" 2>&1 | grep -E "^filter/|time:"
.venv/bin/python crates/pqs-filter/benches/filter_step_numpy.py
ratios=()
for round in $(seq "$ROUNDS"); do
  cargo bench -q -p pqs-filter --bench filter_step -- "filter/step/three-boxes" >/dev/null 2>&1
  line=$(.venv/bin/python crates/pqs-filter/benches/filter_step_numpy.py --only three-boxes |
    grep '^numpy-dense')
  echo "round $round: $line"
  ratios+=("$(sed -E 's/.*, ([0-9.]+)x the Rust step.*/\1/' <<<"$line")")
done
printf '%s\n' "${ratios[@]}" | sort -n |
  awk '{r[NR] = $1} END {printf "numpy-dense/step/three-boxes: median ratio %.1fx over %d rounds (min %.1fx, max %.1fx)\n", r[int((NR + 1) / 2)], NR, r[1], r[NR]}'
