#!/usr/bin/env bash
# Runs each cargo-fuzz target for SECONDS (default 600) with seed corpora made from code: the
# repository's maps, a short simulated log (and, for CDR, its messages). Needs nightly and
# cargo-fuzz (`cargo install cargo-fuzz`). Crashes land in fuzz/artifacts/<target>/; keep each
# as a regression test (see crates/*/tests/fuzz_regressions.rs).
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(map_toml cdr_messages replay_log)

cargo build -q --release -p pqs-cli --bin pqs
seeds=fuzz/seeds
mkdir -p "$seeds/map_toml" "$seeds/replay_log" "$seeds/cdr_messages"
cp maps/*.toml tests/bad/maps/*.toml "$seeds/map_toml/"
target/release/pqs simulate maps/three_boxes.toml -o "$seeds/replay_log/sim-1s.mcap" --duration 1 --seed 1 >/dev/null
target/release/pqs simulate maps/three_boxes.toml -o "$seeds/replay_log/sim-3s-people.mcap" --duration 3 --seed 2 --people-per-minute 30 >/dev/null
if [ ! -x .venv/bin/python ]; then python3 -m venv .venv; fi
.venv/bin/python -c "import mcap" 2>/dev/null || .venv/bin/pip install -q mcap
.venv/bin/python fuzz/seeds.py "$seeds/replay_log/sim-3s-people.mcap" "$seeds/cdr_messages" "$seeds/replay_log/plain-0.5s.mcap"

cd fuzz
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t"
  max_len=4096
  [ "$t" = replay_log ] && max_len=131072
  echo "==> $t for $seconds s"
  cargo +nightly fuzz run -O ${FUZZ_TARGET_DIR:+--target-dir "$FUZZ_TARGET_DIR"} "$t" "corpus/$t" "seeds/$t" -- \
    -max_total_time="$seconds" -max_len="$max_len" -rss_limit_mb=4096 -timeout=20 -print_final_stats=1 \
    2>&1 | tee "$t.log" | grep -E "^(#[0-9]+ +(DONE|INITED)|stat::|==[0-9]+==ERROR|SUMMARY|artifact_prefix|Test unit written)" || true
done
