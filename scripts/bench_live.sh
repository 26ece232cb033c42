#!/usr/bin/env bash
# Benchmark of `pqs live`: detections at 30 Hz and at 1 kHz for 10 s each, published by
# `pqs play --bench-rate` next to the node, in a network namespace that holds only lo.
# Prints per rate: messages lost, publish → region latency (p50/p99), the node's CPU share
# and memory. Needs root (unshare). REALTIME_PRIORITY=N runs the node under SCHED_FIFO at N
# (`--realtime-priority N`) and the player at N − 1 (it spins before each send, and must not
# hold a core the node waits for). Usage: [RATES="30 1000"] [MAP=maps/x.toml]
# [LIVE_ARGS="--filter pqs"] [REALTIME_PRIORITY=10] scripts/bench_live.sh [PQS_BIN] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
pqs=${1:-target/release/pqs}
seconds=${2:-10}
if [ ! -x "$pqs" ]; then
  cargo build -q --release -p pqs-cli --bin pqs
fi
pqs=$(realpath "$pqs")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
map=${MAP:-maps/three_boxes.toml}
"$pqs" simulate "$map" -o "$work/sim.mcap" --duration 20 --seed 3 >/dev/null
tck=$(getconf CLK_TCK)
realtime=${REALTIME_PRIORITY:+--realtime-priority $REALTIME_PRIORITY}
player_realtime=${REALTIME_PRIORITY:+--realtime-priority $((REALTIME_PRIORITY > 1 ? REALTIME_PRIORITY - 1 : 1))}
for rate in ${RATES:-30 1000}; do
  out="$work/$rate"
  mkdir -p "$out"
  domain=$((1 + RANDOM % 200))
  peer="pid=\$(cat $out/live.pid)
    cpu() { awk '{print \$14 + \$15}' /proc/\$pid/stat; }
    c0=\$(cpu); t0=\$(date +%s.%N)
    $pqs play $work/sim.mcap --domain-id $domain --loopback-only $player_realtime --bench-rate $rate \
      --bench-duration $seconds > $out/play.json
    c1=\$(cpu); t1=\$(date +%s.%N)
    rss=\$(awk '/VmRSS/ {print \$2}' /proc/\$pid/status)
    hwm=\$(awk '/VmHWM/ {print \$2}' /proc/\$pid/status)
    echo \"\$c0 \$c1 \$t0 \$t1 \$rss \$hwm\" > $out/node.txt"
  RUST_LOG=${RUST_LOG:-info,rustdds=error,ros2_client=error} timeout -s TERM -k 5 $((seconds + 60)) scripts/netns.sh tests/live/with_node.sh "$out" \
    "$pqs" live --map "$map" ${LIVE_ARGS:-} $realtime --domain-id "$domain" --loopback-only \
    --stats-every 0 :: bash -c "$peer"
  python3 - "$rate" "$out" "$tck" <<'PY'
import json, sys
rate, out, tck = sys.argv[1], sys.argv[2], int(sys.argv[3])
p = json.load(open(f"{out}/play.json"))
c0, c1, t0, t1, rss, hwm = open(f"{out}/node.txt").read().split()
cpu = (float(c1) - float(c0)) / tck / (float(t1) - float(t0))
r = p["region_latency_ms"] or {}
q = p["pose_latency_ms"] or {}
print(f"{rate:>5} Hz: sent {p['detections_sent']} ({p['sent_rate_hz']:.1f}/s), regions back "
      f"{p['regions_received']}, lost {p['lost']}; publish→region p50 {r.get('p50', float('nan')):.3f} ms "
      f"p99 {r.get('p99', float('nan')):.3f} ms max {r.get('max', float('nan')):.3f} ms; "
      f"publish→pose p50 {q.get('p50', float('nan')):.3f} p99 {q.get('p99', float('nan')):.3f} ms; "
      f"node CPU {100 * cpu:.1f} % of one core; RSS {int(rss) / 1024:.1f} MiB (peak {int(hwm) / 1024:.1f} MiB)")
PY
  grep -E "stopped:" "$out/live.log" | sed 's/^/       node: /' || true
done
