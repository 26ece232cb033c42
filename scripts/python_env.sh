#!/usr/bin/env bash
# The Python packages scripts/test.sh needs, installed ahead: `.venv` with the log decoders
# (mcap-ros2-support, rosbags), maturin and, where the live tests run (root, network
# namespaces), cyclonedds; and, when a directory is given, a fresh virtual environment there with
# the wheel test's tools (pytest, hypothesis, mypy), for tests/python/wheel.sh to install the
# wheel into. test.sh runs this in the background while cargo compiles: most of its minute on a
# fresh machine is downloading and unpacking. Nothing is byte-compiled (modules compile when
# first imported). Exits non-zero if a required package does not install; cyclonedds is optional
# (the live step says so when it is missing).
#   scripts/python_env.sh [WHEEL_TEST_VENV]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -c "import mcap_ros2, rosbags" 2>/dev/null ||
  .venv/bin/pip install -q --no-compile mcap-ros2-support rosbags
[ -x .venv/bin/maturin ] || .venv/bin/pip install -q --no-compile "maturin>=1.9.4,<2"
if [ "$(id -u)" = 0 ] && unshare --net -- true 2>/dev/null; then
  .venv/bin/python -c "import cyclonedds" 2>/dev/null ||
    .venv/bin/pip install -q --no-compile cyclonedds || echo "no cyclonedds wheel installs here"
fi
if [ -n "${1:-}" ]; then
  # No pip of its own (ensurepip took 8 of its 26 s): the outer pip installs into it
  # (`--python`, pip >= 22.3), or else the venv's own.
  if python3 -m venv --without-pip "$1" &&
    python3 -m pip --python "$1/bin/python" --version >/dev/null 2>&1; then
    python3 -m pip --python "$1/bin/python" install -q --no-compile pytest hypothesis mypy
  else
    rm -rf "$1" && python3 -m venv "$1"
    "$1/bin/pip" install -q --no-compile pytest hypothesis mypy
  fi
fi
