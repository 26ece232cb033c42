#!/usr/bin/env bash
# Makes pqs-three-boxes.png: the README's two commands' annotated log shown in Lichtblick (the
# open-source fork of Foxglove Studio; same layout format) with docs/foxglove-layout.json, all on
# 127.0.0.1. Not part of the test suite: it needs a Lichtblick web build (build_lichtblick_web.sh
# says how this one was made), chromium (`apt-get install -y chromium`) and node ≥ 18.
#
#   docs/foxglove-screenshot/make_screenshot.sh LICHTBLICK_WEB_DIST [OUT.png]
#
# LICHTBLICK_WEB_DIST is a built web app whose index.html still holds the
# /*LICHTBLICK_SUITE_DEFAULT_LAYOUT_PLACEHOLDER*/ marker (every upstream web build does).
# Environment: PQS_BIN (default target/release/pqs), CHROMIUM (default /usr/bin/chromium),
# PORT (8765), SHOT_FRACTION (where to seek, 0..1, default 0.80), SHOT_WAIT (seconds after
# opening, 30), SHOT_PLAY_SECONDS (wall seconds played from the seek point, 10: belief markers
# are sent as changes with a full redraw every 5 s of log time, and a seek shows only each
# topic's last message), WORK (scratch directory, default a new temporary one).
#
# The layout gets in as in Lichtblick's Dockerfile: its JSON, unchanged, replaces the
# default-layout placeholder in a copy of index.html, so a fresh browser profile opens with it.
# The log is opened with ?ds=remote-file&ds.url=http://127.0.0.1:PORT/annotated.mcap&time=….
# Headless playback runs slower than real time, so two runs differ in the moment shown.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
dist=$(readlink -f "${1:?usage: make_screenshot.sh LICHTBLICK_WEB_DIST [OUT.png]}")
out=$(readlink -f "${2:-$here/pqs-three-boxes.png}")
pqs=$(readlink -f "${PQS_BIN:-$root/target/release/pqs}")
port=${PORT:-8765}
work=${WORK:-$(mktemp -d)}
mkdir -p "$work"

# 1. The log, with the README's two commands.
cd "$work"
if [ ! -s annotated.mcap ]; then
  "$pqs" simulate "$root/maps/three_boxes.toml" -o sim.mcap --images --image-rate 10
  "$pqs" replay sim.mcap -o annotated.mcap
fi

# 2. A copy of the web app that opens with the layout.
rm -rf "$work/site"
cp -r "$dist" "$work/site"
python3 - "$work/site/index.html" "$root/docs/foxglove-layout.json" <<'PY'
import sys
html_path, layout_path = sys.argv[1:]
html = open(html_path).read()
marker = "/*LICHTBLICK_SUITE_DEFAULT_LAYOUT_PLACEHOLDER*/"
assert marker in html, "index.html has no default-layout placeholder"
open(html_path, "w").write(html.replace(marker, open(layout_path).read()))
PY

# 3. The app and the log on loopback (range requests and CORS).
python3 "$here/serve.py" "$work/site" "$port" "$work/annotated.mcap" &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  curl -sf -o /dev/null "http://127.0.0.1:$port/" && break
  sleep 0.2
done

# 4. Headless chromium through puppeteer-core, installed into the scratch directory.
cp "$here/shoot.mjs" "$work/"
[ -d "$work/node_modules/puppeteer-core" ] || (cd "$work" && PUPPETEER_SKIP_DOWNLOAD=1 npm i -s puppeteer-core@24)
t=$(python3 "$here/mcap_time.py" "$work/annotated.mcap" "${SHOT_FRACTION:-0.80}")
url="http://127.0.0.1:$port/?ds=remote-file&ds.url=http://127.0.0.1:$port/annotated.mcap&time=$t"
mkdir -p "$(dirname "$out")"
(cd "$work" && SHOT_PLAY_SECONDS=${SHOT_PLAY_SECONDS:-10} node shoot.mjs "$url" "$out" "${SHOT_WAIT:-30}")
echo "screenshot: $out"
