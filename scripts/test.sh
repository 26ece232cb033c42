#!/usr/bin/env bash
# The whole test suite: formatting, lints (benchmarks and fuzz targets included, type-checked),
# docs, unit, property, end-to-end, Python and live tests. Run from anywhere; exits non-zero on
# the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s  [%dm%02ds]\n' "$*" $((SECONDS / 60)) $((SECONDS % 60)); }

step "cargo fmt --check"
cargo fmt --all --check

# The Python packages of the later steps download and unpack while cargo compiles.
python_work=$(mktemp -d)
trap 'kill "$python_env" 2>/dev/null || true; rm -rf "$python_work"' EXIT
scripts/python_env.sh "$python_work/wheel-test-venv" > "$python_work/python_env.log" 2>&1 &
python_env=$!

step "cargo clippy (all targets and the fuzz targets, warnings are errors)"
# Clippy type-checks the fuzz targets (a workspace member) but never links them, so libFuzzer's
# C++ need not be compiled: point libfuzzer-sys's build script at a library it will not open.
export CUSTOM_LIBFUZZER_PATH="$PWD/target/no-libfuzzer/libfuzzer.a"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "cargo test"
# The end-to-end tests use the pqs binary this same build makes for pqs-cli's tests.
# cargo runs test binaries one after another, and the fault and end-to-end ones mostly wait on
# child processes: run_tests.py runs the binaries of the same build two at a time.
export PQS_TEST_BIN="$PWD/target/debug/pqs"
# The doctests compile while the binaries run. pqs-py has none, but `--doc` overrides its
# `doctest = false` and cargo built it and pyo3 for them (40 s): it is left out. That selection
# keeps the test build's features only because the workspace-hack crate asks for the union.
# The wheel (maturin, dev profile) builds in the same pool, for the wheel step below.
if ! wait "$python_env"; then
  echo "scripts/python_env.sh failed:" >&2
  cat "$python_work/python_env.log" >&2
  exit 1
fi
cat "$python_work/python_env.log"
python3 scripts/run_tests.py --workspace --also "cargo test --workspace --doc --exclude pqs-py" \
  --also "cd crates/pqs-py && ../../.venv/bin/maturin build --quiet -o '$python_work/wheels'"

step "python: mcap-ros2-support and rosbags decode a simulated and an annotated log"
test -x target/debug/pqs # built by cargo test above
pylogs=$python_work/logs
mkdir "$pylogs"
target/debug/pqs simulate maps/three_boxes.toml -o "$pylogs/sim.mcap" --duration 20 --seed 11
target/debug/pqs replay "$pylogs/sim.mcap" -o "$pylogs/annotated.mcap" > /dev/null
.venv/bin/python tests/python/decode_log.py "$pylogs/sim.mcap" --expect-frames 600
.venv/bin/python tests/python/decode_log.py "$pylogs/annotated.mcap" --expect-frames 600 --annotated \
  --layout docs/foxglove-layout.json
.venv/bin/python tests/python/decode_rosbags.py "$pylogs/annotated.mcap"

step "live: pqs live end to end and Cyclone DDS (Python) as its peer, in network namespaces of lo only"
if [ "$(id -u)" = 0 ] && unshare --net -- true 2>/dev/null; then
  # Ignored by default (they need root): the build of the cargo test step, run here.
  cargo test --workspace -q --test live -- --ignored
  if .venv/bin/python -c "import cyclonedds" 2>/dev/null; then # installed by python_env.sh
    tests/live/cyclone.sh target/debug/pqs
  else
    echo "skipped: no cyclonedds wheel installs here (the Rust live tests ran)"
  fi
else
  echo "skipped: live DDS tests need root (unshare --net)"
fi

step "python: the pqs wheel (built above; a fresh venv, pytest, stubtest)"
PQS_BIN="$PWD/target/debug/pqs" PQS_WHEEL_TEST_VENV="$python_work/wheel-test-venv" \
  PQS_WHEEL_DIR="$python_work/wheels" tests/python/wheel.sh

# The benchmarks are type-checked by clippy --all-targets above; building them in release
# again would add minutes to a run that must stay under 30 on two cores.

echo
echo "all checks passed in $((SECONDS / 60))m$((SECONDS % 60))s"
