#!/usr/bin/env bash
# The filter-step benchmark against NumPy, in one run: criterion (Rust), then the NumPy
# script on the matrices the Rust benchmark exported. NumPy goes into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -c "import numpy" 2>/dev/null || .venv/bin/pip install -q numpy
cargo bench -p pqs-filter --bench filter_step -- "filter/" 2>&1 | grep -E "^filter/|time:"
.venv/bin/python crates/pqs-filter/benches/filter_step_numpy.py
