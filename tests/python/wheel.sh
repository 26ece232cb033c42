#!/usr/bin/env bash
# The `pqs` wheel as a user gets it, built with the dev profile: a fresh virtual environment
# with the wheel installed, pytest (tests/python) and mypy's stubtest against the stubs.
# `maturin build --release` (the README's) is the same code optimised; the dev profile reuses
# the dependencies `cargo test` just built, where a release build took 7 of CI's minutes.
# PQS_BIN names the `pqs` binary the tests compare with (default target/debug/pqs).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# PQS_WHEEL_TEST_VENV: a fresh venv holding the test tools, made ahead by scripts/python_env.sh
# (test.sh does, while cargo compiles); without it, one is made here. Either way .venv holds
# maturin.
test_venv=${PQS_WHEEL_TEST_VENV:-}
if [ -z "$test_venv" ]; then
  test_venv=$work/venv
  scripts/python_env.sh "$test_venv"
fi
# PQS_WHEEL_DIR: where the wheel was built ahead (test.sh builds it while the Rust tests run).
wheels=${PQS_WHEEL_DIR:-}
if [ -z "$wheels" ]; then
  wheels=$work/wheels
  (cd crates/pqs-py && "$root/.venv/bin/maturin" build --quiet -o "$wheels")
fi
if [ -x "$test_venv/bin/pip" ]; then
  "$test_venv/bin/pip" install -q --no-compile "$wheels"/pqs-*.whl
else
  python3 -m pip --python "$test_venv/bin/python" install -q --no-compile "$wheels"/pqs-*.whl
fi
export PQS_BIN=${PQS_BIN:-$root/target/debug/pqs}
"$test_venv/bin/python" -m pytest -q -p no:cacheprovider tests/python
"$test_venv/bin/python" -m mypy.stubtest pqs
