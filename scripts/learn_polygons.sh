#!/usr/bin/env bash
# `pqs map learn` on landmarks no box fits: the three-box scene with two boxes replaced by
# polygons (a hexagonal column and a triangular wedge; an octagon and a pentagon), each
# simulated for 300 s on seeds 4-7 and learned twice, with `--boxes-only` and without. Prints
# per log the landmarks written as polygons and, against the true map, the size error of each
# landmark (%, from the footprint's area when it is not a box) and the signature agreement.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p pqs-cli
pqs=target/release/pqs
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work" <<'PY'
import math, sys
base = open("maps/three_boxes.toml").read()
red = "center = [0.0, 0.0]\nsize = [0.6, 0.4]\nyaw_deg = 0.0"
green = "center = [3.2, 0.6]\nsize = [0.4, 0.4]\nyaw_deg = 15.0"
def ring(n, r, phase, cx=0.0, cy=0.0):
    return "polygon = [" + ", ".join(
        "[%.4f, %.4f]" % (cx + r * math.cos(2 * math.pi * k / n + phase),
                          cy + r * math.sin(2 * math.pi * k / n + phase)) for k in range(n)) + "]"
maps = {
    "column-wedge": (ring(6, 0.35, 0.3), "polygon = [[2.9, 0.3], [3.6, 0.5], [3.1, 1.0]]"),
    "octagon-pentagon": (ring(8, 0.4, 0.2), ring(5, 0.3, 0.0, 3.2, 0.6)),
}
for name, (r, g) in maps.items():
    text = base.replace(red, r).replace(green, g).replace('"three-boxes"', '"%s"' % name)
    assert text.count("polygon") == 2
    open("%s/%s.toml" % (sys.argv[1], name), "w").write(text)
PY
sizes() { awk '/^landmark/{f=1;next} /^centre RMS/{f=0} f{printf "%s %s%%  ", $1, $3}'; }
agreement() { grep -o "same signature at [0-9.]* %" | awk '{print $4 " %"}'; }
echo "map | seed | written as polygons | boxes only: size error, agreement | with polygons: size error, agreement"
for name in column-wedge octagon-pentagon; do
  for seed in 4 5 6 7; do
    log=$work/$name-$seed.mcap
    $pqs simulate "$work/$name.toml" -o "$log" --duration 300 --seed "$seed" > /dev/null 2>&1
    boxes=$($pqs map learn "$log" -o "$work/boxes.toml" --truth "$work/$name.toml" --boxes-only 2>&1)
    auto=$($pqs map learn "$log" -o "$work/auto.toml" --truth "$work/$name.toml" 2>&1)
    polygons=$(grep -B2 '^polygon' "$work/auto.toml" | grep '^id' | cut -d'"' -f2 | tr '\n' ' ')
    echo "$name | $seed | ${polygons:-none} | $(sizes <<< "$boxes"), $(agreement <<< "$boxes") |" \
      "$(sizes <<< "$auto"), $(agreement <<< "$auto")"
  done
done
