#!/usr/bin/env bash
# Runs a `pqs live` node and a peer next to it, then stops the node with SIGINT.
#   with_node.sh OUTDIR NODE_CMD... :: PEER_CMD...
# Run it inside scripts/netns.sh (DDS must stay on lo). The node logs to OUTDIR/live.log and
# its exit code goes to OUTDIR/live.rc; the script exits with the peer's exit code (99 when
# the node never said it was ready). Every wait is bounded; on exit or TERM both children are
# killed.
set -uo pipefail
out=$1
shift
node=()
while [ "$#" -gt 0 ] && [ "$1" != "::" ]; do
  node+=("$1")
  shift
done
shift || true
peer=("$@")
node_pid=
peer_pid=
cleanup() {
  for p in $peer_pid $node_pid; do
    kill -KILL "$p" 2>/dev/null || true
  done
}
trap cleanup EXIT
trap 'exit 143' TERM INT

"${node[@]}" >"$out/live.out" 2>"$out/live.log" &
node_pid=$!
echo "$node_pid" >"$out/live.pid"
for _ in $(seq 1 400); do
  grep -q "live::node\] ready" "$out/live.log" 2>/dev/null && break
  kill -0 "$node_pid" 2>/dev/null || break
  sleep 0.05
done
if ! grep -q "live::node\] ready" "$out/live.log" 2>/dev/null; then
  echo "with_node: the node did not start:" >&2
  cat "$out/live.log" >&2
  exit 99
fi

"${peer[@]}" &
peer_pid=$!
wait "$peer_pid"
rc=$?
peer_pid=

# SIGINT, then up to 10 s for a clean exit.
kill -INT "$node_pid" 2>/dev/null || true
node_rc=
for _ in $(seq 1 200); do
  if ! kill -0 "$node_pid" 2>/dev/null; then
    wait "$node_pid"
    node_rc=$?
    break
  fi
  sleep 0.05
done
if [ -z "$node_rc" ]; then
  echo "with_node: the node did not stop on SIGINT within 10 s" >&2
  node_rc=124
fi
node_pid=
echo "$node_rc" >"$out/live.rc"
exit "$rc"
