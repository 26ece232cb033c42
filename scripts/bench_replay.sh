#!/usr/bin/env bash
# Replay throughput against Python, in one run: criterion's in-process replay of a 10,000-frame
# log (decode + perceive + PP + the paper filter; and with the best mode's particle tracker),
# the `pqs replay --filter pqs` process end to end on the same file, and Python's
# mcap-ros2-support only decoding it. Python packages go into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -c "import mcap_ros2" 2>/dev/null || .venv/bin/pip install -q mcap-ros2-support
cargo bench -p pqs-cli --bench replay 2>&1 | grep -E "^(replay|replay-best|replay-annotated|decode)/|time:|thrpt:"
cargo build -q --release -p pqs-cli
log=target/bench-replay-10000.mcap
times=()
for _ in 1 2 3 4 5; do
  start=$(date +%s.%N)
  target/release/pqs replay "$log" --filter pqs > /dev/null
  end=$(date +%s.%N)
  times+=("$(echo "$end - $start" | bc -l)")
done
process=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 3p)
python=$(.venv/bin/python crates/pqs-cli/benches/decode_mcap_ros2.py "$log" 3)
python_s=$(echo "$python" | .venv/bin/python -c "import json,sys; print(json.load(sys.stdin)['median_s'])")
echo "pqs replay --filter pqs process (incl. start-up and map derivation), median of 5: ${process} s"
echo "python mcap-ros2-support decode only, median of 3: ${python_s} s"
echo "ratio python/pqs-process: $(echo "$python_s / $process" | bc -l | cut -c1-6)"
