#!/usr/bin/env bash
# Regenerates docs/results.md: the paper's experiment (full relations, the paper's loops)
# against the paper, the same experiment under the defaults (observable relations, the tour),
# and a five-seed table of the best mode on the shipped maps. Release build; about 10 minutes
# on two cores. Usage: scripts/results.sh [seeds, default "1 2 3 4 5"]
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-1 2 3 4 5}
cargo build --release -q -p pqs-cli
pqs=target/release/pqs
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

$pqs experiment --seed 2016 --relations full --route loops --markdown "$tmp/full.md" > /dev/null
$pqs experiment --seed 2016 --relations observable --route tour --markdown "$tmp/observable.md" > /dev/null

configs=(
  "three_boxes-full-loops|--relations full --route loops"
  "three_boxes-observable-loops|--relations observable --route loops"
  "three_boxes-observable-tour|--relations observable --route tour"
  "room_6-observable-tour|maps/room_6.toml --route tour"
  "warehouse_24-observable-tour|maps/warehouse_24.toml --route tour"
)
for c in "${configs[@]}"; do
  name=${c%%|*}
  args=${c#*|}
  for s in $seeds; do
    # shellcheck disable=SC2086
    $pqs experiment $args --seed "$s" --report "$tmp/$name-$s.json" > /dev/null
  done
done

{
  sed -n '1,/^## Against the paper/p' "$tmp/full.md" | sed '$d'
  echo "The figures below come from \`scripts/results.sh\`, which runs each command shown."
  echo
  sed -n '/^## Against the paper/,$p' "$tmp/full.md"
  echo
  echo "## The same experiment under the defaults: observable regions, the tour"
  echo
  echo '```'
  echo "cargo run --release -p pqs-cli -- experiment --seed 2016 --runs 3 --duration 105.4 --relations observable --route tour --markdown docs/results.md"
  echo '```'
  echo
  sed -n '/^## Against the paper/,$p' "$tmp/observable.md" | sed 's/^## /### /'
  echo
  echo "## Five seeds on the shipped maps"
  echo
  echo "Best mode, \`pqs experiment [MAP] --seed S\` (3 runs × 105.4 s, models fitted on seed S + 1000003) for S in $seeds:"
  echo "exact and neighbour accuracy (min / mean over seeds), the mean of the median distance from"
  echo "the true position to the answer's centroid, and on how many seeds paper-mode PQS beats PP"
  echo "with 0 and with 1 landmark in view."
  echo
  python3 - "$tmp" $seeds "${configs[@]}" <<'PY'
import json, sys
tmp = sys.argv[1]
rest = sys.argv[2:]
seeds = [a for a in rest if "|" not in a]
configs = [a for a in rest if "|" in a]
print("| map, relations, route | exact min | exact mean | neighbour min | neighbour mean | median dist (m) | PQS > PP @0 | @1 |")
print("|---|---|---|---|---|---|---|---|")
for c in configs:
    name, args = c.split("|", 1)
    a, n, d, w0, w1 = [], [], [], 0, 0
    for s in seeds:
        r = json.load(open(f"{tmp}/{name}-{s}.json"))
        o = r["modes"]["best"]["overall"]
        a.append(o["accuracy"]); n.append(o["accuracy_n"]); d.append(o["median_distance_m"])
        pqs = {b["objects"]: b["accuracy"] for b in r["modes"]["pqs"]["by_objects"]}
        pp = {b["objects"]: b["accuracy"] for b in r["modes"]["pp"]["by_objects"]}
        w0 += pqs.get(0, 0) > pp.get(0, 0)
        w1 += pqs.get(1, 0) > pp.get(1, 0)
    k = len(seeds)
    print(f"| `{args}` | {min(a):.3f} | {sum(a)/k:.3f} | {min(n):.3f} | {sum(n)/k:.3f} | {sum(d)/k:.2f} | {w0}/{k} | {w1}/{k} |")
PY
} > docs/results.md
echo "wrote docs/results.md"
