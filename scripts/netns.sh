#!/usr/bin/env bash
# Runs a command inside a new network namespace that holds only `lo` (up, multicast on), so
# DDS discovery and traffic cannot leave this machine. Needs root (unshare --net).
#   scripts/netns.sh pqs live --map maps/three_boxes.toml --loopback-only
# Exits 97 when the namespace cannot be made or holds anything but lo.
set -euo pipefail
if [ "$#" -eq 0 ]; then
  echo "usage: scripts/netns.sh COMMAND [ARGS...]" >&2
  exit 2
fi
exec unshare --net -- bash -c '
  set -e
  ip link set lo up
  ip link set lo multicast on
  links=$(ip -o link show | wc -l)
  if [ "$links" != 1 ]; then
    echo "netns: expected only lo, found $links links" >&2
    exit 97
  fi
  exec "$@"
' netns "$@"
