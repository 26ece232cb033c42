#!/usr/bin/env bash
# The `pqs` wheel as a user gets it, built with the dev profile: a fresh virtual environment
# with the wheel installed, pytest (tests/python) and mypy's stubtest against the stubs.
# `maturin build --release` (the README's) is the same code optimised; the dev profile reuses
# the dependencies `cargo test` just built, where a release build took 7 of CI's minutes.
# PQS_BIN names the `pqs` binary the tests compare with (default target/debug/pqs).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
venv=$root/.venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
[ -x "$venv/bin/maturin" ] || "$venv/bin/pip" install -q --no-compile "maturin>=1.9.4,<2"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd crates/pqs-py && "$venv/bin/maturin" build --quiet -o "$work/wheels")
# The throwaway venv gets no pip of its own (ensurepip took 8 of its 26 s): the outer pip installs
# into it (`--python`, pip >= 22.3), without byte-compiling (7 s; modules compile when imported).
if python3 -m venv --without-pip "$work/venv" && python3 -m pip --python "$work/venv/bin/python" --version >/dev/null 2>&1; then
  python3 -m pip --python "$work/venv/bin/python" install -q --no-compile "$work"/wheels/pqs-*.whl pytest hypothesis mypy
else
  rm -rf "$work/venv" && python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install -q --no-compile "$work"/wheels/pqs-*.whl pytest hypothesis mypy
fi
export PQS_BIN=${PQS_BIN:-$root/target/debug/pqs}
"$work/venv/bin/python" -m pytest -q -p no:cacheprovider tests/python
"$work/venv/bin/python" -m mypy.stubtest pqs
