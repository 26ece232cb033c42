#!/usr/bin/env bash
# Regenerates docs/results.md: the paper's experiment (full relations, the paper's loops)
# against the paper, the same experiment under the defaults (observable relations, the tour),
# and ten seeds (`pqs experiment --seeds`) of every configuration on the shipped maps. Release
# build; about 4 minutes on two cores (seeds run two at a time). Usage: scripts/results.sh [seeds, default 10]
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-10}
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
  # shellcheck disable=SC2086
  $pqs experiment $args --seed 1 --seeds "$seeds" --report "$tmp/$name.json" \
    --markdown "$tmp/$name.md" > /dev/null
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
  echo "## $seeds seeds: the paper's experiment"
  echo
  echo "The same protocol (3 runs × 105.4 s, models fitted on seed S + 1000003) once per seed"
  echo "S = 1…$seeds. Every accuracy is the mean ± standard deviation over seeds with the minimum;"
  echo "the 95 % interval of the mean is Student's t over seeds (independent simulations). Within"
  echo "one seed, \`pqs replay\` and \`pqs experiment\` give each accuracy a 95 % interval from a"
  echo "bootstrap over 10-s blocks of frames, because frames at 30 Hz are strongly correlated."
  echo "The paper's mix of landmarks per frame is its route's: the loops give it on every seed"
  echo "under either relation model (the same simulated frames); the tour, which drives to every"
  echo "mapped region, sees other mixes."
  echo
  for name in three_boxes-full-loops three_boxes-observable-loops three_boxes-observable-tour; do
    sed -n '/^Reproduce with/,$p' "$tmp/$name.md"
    echo
  done
  echo "## $seeds seeds on the shipped maps"
  echo
  echo "Best mode over the same seeds: exact and neighbour accuracy (min / mean over seeds), the"
  echo "mean of the median distance from the true position to the answer's centroid, and on how"
  echo "many seeds paper-mode PQS beats PP with 0 and with 1 landmark in view."
  echo
  python3 - "$tmp" "${configs[@]}" <<'PY'
import json, sys
tmp = sys.argv[1]
configs = sys.argv[2:]
print("| map, relations, route | exact min | exact mean | neighbour min | neighbour mean | median dist (m) | PQS > PP @0 | @1 |")
print("|---|---|---|---|---|---|---|---|")
for c in configs:
    name, args = c.split("|", 1)
    r = json.load(open(f"{tmp}/{name}.json"))
    a, n = r["modes"]["best"]["accuracy"], r["modes"]["best"]["accuracy_n"]
    seeds = r["per_seed"]
    d = [s["modes"]["best"]["overall"]["median_distance_m"] for s in seeds]
    def beats(s, b):
        q = s["modes"]["pqs"]["by_objects"][b]["accuracy"]
        p = s["modes"]["pp"]["by_objects"][b]["accuracy"]
        return q is not None and p is not None and q > p
    w0 = sum(beats(s, 0) for s in seeds)
    w1 = sum(beats(s, 1) for s in seeds)
    k = len(seeds)
    print(f"| `{args}` | {a['min']:.3f} | {a['mean']:.3f} | {n['min']:.3f} | {n['mean']:.3f} | {sum(d)/k:.2f} | {w0}/{k} | {w1}/{k} |")
PY
} > docs/results.md
echo "wrote docs/results.md"
