#!/usr/bin/env bash
# `pqs live` with Eclipse Cyclone DDS (Python) as the peer, in a network namespace holding
# only lo; Cyclone on lo without multicast (cyclone_lo.xml), RustDDS --loopback-only, a random
# domain. The peer publishes a simulated log's detections and checks /pqs/region frame for
# frame against `pqs replay --csv` (no odometry on either side), checks the belief markers and
# that a /pqs/map reader joining after the last frame still gets the map, then sends a reset.
#   tests/live/cyclone.sh PQS_BIN [PYTHON]
set -euo pipefail
cd "$(dirname "$0")/../.."
pqs=$(realpath "$1")
python=${2:-.venv/bin/python}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$pqs" simulate maps/three_boxes.toml -o "$work/sim.mcap" --duration 10 --seed 9 >/dev/null
"$pqs" replay "$work/sim.mcap" --map maps/three_boxes.toml --filter best \
  --no-odom --no-camera-info --csv "$work/replay.csv" >/dev/null
domain=$((1 + RANDOM % 200))
export CYCLONEDDS_URI="file://$PWD/tests/python/cyclone_lo.xml"
rc=0
RUST_LOG=info,rustdds=warn,ros2_client=warn timeout -s TERM -k 5 120 scripts/netns.sh tests/live/with_node.sh "$work" \
  "$pqs" live --map maps/three_boxes.toml --domain-id "$domain" --loopback-only --no-odom --service-mapping cyclone :: \
  "$python" tests/python/cyclone_peer.py "$work/sim.mcap" --domain "$domain" \
  --expect-csv "$work/replay.csv" --call-reset-service || rc=$?
if [ "$rc" != 0 ]; then
  echo "cyclone peer failed ($rc); node log:" >&2
  cat "$work/live.log" >&2
  exit 1
fi
grep -q "reset to the uniform belief (topic)" "$work/live.log" || {
  echo "the node did not see Cyclone's reset; node log:" >&2
  cat "$work/live.log" >&2
  exit 1
}
grep -q "reset to the uniform belief (service)" "$work/live.log" || {
  echo "the node did not serve Cyclone's reset call; node log:" >&2
  cat "$work/live.log" >&2
  exit 1
}
[ "$(cat "$work/live.rc")" = 0 ] || { echo "node exit code $(cat "$work/live.rc")" >&2; exit 1; }
echo "cyclone: 300 frames equal to replay, belief markers, the map to a late reader, reset topic and service seen, node stopped cleanly"
