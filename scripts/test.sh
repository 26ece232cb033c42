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

step "cargo test (clippy and rustdoc check the workspace's crates as this build compiles them)"
# `cargo clippy` and `cargo doc` would check every dependency a second time (clippy alone
# spent 504 of its 668 CPU-s there): the test build's rustc for the workspace's own crates is
# scripts/lint_rustc.py, clippy-driver with the lints `cargo clippy -- -D warnings` sets, then
# rustdoc with warnings as errors on what `cargo doc --workspace --no-deps` documents. Every
# target is built (benchmarks, examples and the fuzz targets too; not --all-targets, which
# would build the empty harnesses of the libraries marked `test = false`), so every target is
# linted. The binding (pqs-py) is linted and documented by the wheel's build in the pool.
# The fuzz targets link against an empty stand-in for libFuzzer: their tests call them on
# seeds, nothing calls into libFuzzer, and its C++ need not be compiled.
export RUSTC_WORKSPACE_WRAPPER="$PWD/scripts/lint_rustc.py"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
mkdir -p target/no-libfuzzer
printf '!<arch>\n' > target/no-libfuzzer/libfuzzer.a # an empty static library
export CUSTOM_LIBFUZZER_PATH="$PWD/target/no-libfuzzer/libfuzzer.a" CUSTOM_LIBFUZZER_STD_CXX=none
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
python3 scripts/run_tests.py --workspace --tests --benches --examples \
  --also "cargo test --workspace --doc --exclude pqs-py" \
  --also "scripts/lint_rustc.py --self-test" \
  --also "cd crates/pqs-py && ../../.venv/bin/maturin build --quiet -o '$python_work/wheels'"

scripts/lint_rustc.py --expect-documented target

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

# The benchmarks are built and linted by the cargo test step (not run: their set-up alone
# costs 35 CPU-s in a dev build); building them in release would add minutes.

echo
echo "all checks passed in $((SECONDS / 60))m$((SECONDS % 60))s"
