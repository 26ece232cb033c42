#!/usr/bin/env bash
# The whole test suite: formatting, lints, docs, unit, property and end-to-end tests, and
# the benchmarks compiled. Run from anywhere; exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (all targets, warnings are errors)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "cargo test"
cargo test --workspace

step "benchmarks compile"
cargo bench --workspace --no-run --quiet

echo
echo "all checks passed"
