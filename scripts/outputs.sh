#!/usr/bin/env bash
# Writes what a `pqs` binary prints for a fixed set of inputs into OUT, so that two builds can be
# compared byte for byte (`diff -r`): the check behind "behaviour did not change" in a refactor.
#
#   scripts/outputs.sh target/release/pqs /tmp/outputs-before
#   … change, build …
#   scripts/outputs.sh target/release/pqs /tmp/outputs-after && diff -r /tmp/outputs-{before,after}
#
# Covers the demo (text and JSON), simulated logs (detections, images, two maps), their replay
# with every filter (CSV, report JSON, the annotated log), replay from images, `pqs fit`, and
# `map info` of every map in maps/.
set -euo pipefail
bin=$(realpath "$1")
out=$2
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
cd "$out"

"$bin" demo > demo.txt
"$bin" demo --json > demo.json
for m in "$root"/maps/*.toml; do
    name=$(basename "$m" .toml)
    "$bin" map info --json "$m" > "info_$name.json"
done
"$bin" map info --json --relations full "$root/maps/three_boxes.toml" > info_three_full.json

"$bin" simulate "$root/maps/three_boxes.toml" -o three.mcap --seed 3 --duration 30 --runs 2 > /dev/null
"$bin" simulate "$root/maps/room_6.toml" -o room.mcap --seed 3 --duration 30 > /dev/null
"$bin" simulate "$root/maps/three_boxes.toml" -o images.mcap --seed 5 --duration 6 --images \
    --image-rate 10 > /dev/null
for log in three room; do
    "$bin" replay "$log.mcap" --filter all --csv "$log.csv" --report "$log.report.json" \
        -o "$log.annotated.mcap" > "$log.replay.txt"
done
"$bin" replay images.mcap --from-images --filter best --csv images.csv \
    --report images.report.json > images.replay.txt
"$bin" fit three.mcap -o three.models.json > fit.txt
"$bin" replay three.mcap --filter learned --models three.models.json --csv learned.csv \
    > learned.replay.txt
sha256sum ./*.mcap > logs.sha256
