#!/usr/bin/env bash
# Throughput of `pqs replay -o` (the annotated log: every input message, /pqs/region, /pqs/belief,
# /pqs/pose, /pqs/accuracy, the map and belief markers and the true path) in paper mode, as a
# user runs it: the whole process, start-up, map derivation and the file's fsync included.
# Frames/s of the median of five runs, with and without -o, on a simulated three-box log of
# FRAMES frames (default 100,000); BIN (default target/release/pqs) may be another build, and
# BASE a second one timed alternately in the same run (ratios from one run are what count).
#
#   scripts/bench_annotate.sh [BIN [BASE]]        FRAMES=30000 scripts/bench_annotate.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/pqs}
base=${2:-}
frames=${FRAMES:-100000}
if [ "$bin" = target/release/pqs ]; then
  cargo build -q --release -p pqs-cli
fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
# At 30 Hz; the simulator writes one frame per camera image time.
seconds=$(echo "($frames + 29) / 30" | bc)
frames=$((seconds * 30))
"$bin" simulate maps/three_boxes.toml -o "$dir/log.mcap" --duration "$seconds" > /dev/null 2>&1
took() {
  local start end
  start=$(date +%s.%N)
  "$@" > /dev/null
  end=$(date +%s.%N)
  echo "$end - $start" | bc -l
}
median() { printf '%s\n' "$@" | sort -g | sed -n 3p; }
declare -A times
labels=(annotated plain)
[ -n "$base" ] && labels+=(base-annotated)
for _ in 1 2 3 4 5; do
  times[annotated]+=" $(took "$bin" replay "$dir/log.mcap" --filter pqs -o "$dir/out.mcap")"
  times[plain]+=" $(took "$bin" replay "$dir/log.mcap" --filter pqs)"
  if [ -n "$base" ]; then
    times[base-annotated]+=" $(took "$base" replay "$dir/log.mcap" --filter pqs -o "$dir/base.mcap")"
  fi
done
echo "three-box log: $frames frames, $(stat -c %s "$dir/log.mcap") bytes; annotated $(stat -c %s "$dir/out.mcap") bytes"
for l in "${labels[@]}"; do
  # shellcheck disable=SC2086
  m=$(median ${times[$l]})
  op=replay-$l
  [ "$l" = plain ] && op=replay
  echo "$op/three-boxes/$frames: median of 5 ${m} s, $(echo "$frames / $m" | bc) frames/s (runs:${times[$l]})"
done
if [ -n "$base" ]; then
  # shellcheck disable=SC2086
  echo "ratio base/new (annotated): $(echo "$(median ${times[base-annotated]}) / $(median ${times[annotated]})" | bc -l | cut -c1-5)"
fi
