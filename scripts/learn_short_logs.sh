#!/usr/bin/env bash
# `pqs map learn` against issue 16's targets on short and full-lap logs: for each map, duration
# and seed, simulate, learn with `--truth`, and replay the log on the true map and on the
# learned one (`--truth-map`). Prints per log the centre RMS (m), the largest size error (%),
# the signature agreement (%), the landmarks the learner warns about (seen whole too little,
# left out, or fitting two footprints), those it lacks (never detected) and any it has that the
# true map does not,
# and the best mode's exact accuracy (%) on both maps. Override MAPS, DURATIONS or SEEDS, ROUTE
# (`tour`, the default, or `loops`) for the simulated route, and PQS to measure another build of
# the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
pqs=${PQS:-}
if [ -z "$pqs" ]; then
  cargo build -q --release -p pqs-cli
  pqs=target/release/pqs
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
maps=${MAPS:-"three_boxes room_6"}
durations=${DURATIONS:-"60 300"}
seeds=${SEEDS:-"1 2 3 4 5 6 7 8 9 10 11 12"}
route=${ROUTE:-tour}
best() { awk '$1 == "best" {print $2}'; }
echo "map | s | seed | centre RMS (m) | largest size error (%) | agreement (%) | warned | best on true map | best on learned map"
for map in $maps; do
  for duration in $durations; do
    for seed in $seeds; do
      log=$work/$map-$duration-$seed.mcap
      $pqs simulate "maps/$map.toml" -o "$log" --duration "$duration" --seed "$seed" --route "$route" > /dev/null 2>&1
      learned=$($pqs map learn "$log" -o "$work/learned.toml" --truth "maps/$map.toml" 2>&1)
      rms=$(grep -o "centre RMS [0-9.]*" <<< "$learned" | awk '{print $3}')
      size=$(grep -o "largest size error [0-9.]*" <<< "$learned" | awk '{print $4}')
      agreement=$(grep -o "same signature at [0-9.]*" <<< "$learned" | awk '{print $4}')
      warned=$( (grep -o 'warning: landmark "[^"]*" was \(never \)\?seen whole' <<< "$learned" || true) | cut -d'"' -f2 | tr '\n' ' ')
      left_out=$( (grep -o 'warning: landmark "[^"]*" left out' <<< "$learned" || true) | cut -d'"' -f2 | sed 's/$/ (left out)/' | tr '\n' ' ')
      two_ways=$( (grep -o 'warning: landmark "[^"]*": its views fit two footprints' <<< "$learned" || true) | cut -d'"' -f2 | sed 's/$/ (fits two ways)/' | tr '\n' ' ')
      missing=$( (grep -o '^missing: .*' <<< "$learned" || true) | cut -d' ' -f2- | tr -d ',' | sed 's/\([^ ]*\)/\1 (missing)/g')
      extra=$( (grep -o '^extra: .*' <<< "$learned" || true) | cut -d' ' -f2- | tr -d ',' | sed 's/\([^ ]*\)/\1 (extra)/g')
      on_true=$($pqs replay "$log" --map "maps/$map.toml" 2>/dev/null | best)
      on_learned=$($pqs replay "$log" --map "$work/learned.toml" --truth-map "maps/$map.toml" 2>/dev/null | best)
      echo "$map | $duration | $seed | $rms | $size | $agreement | ${warned}${left_out:-}${two_ways:-}${missing:+$missing }${extra:+$extra } | $on_true | $on_learned"
    done
  done
done
