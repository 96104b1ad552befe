#!/usr/bin/env bash
# The cost of levels of detail at ingest (issue 22), over 16 places on the
# demo site: for each, one 31k-point scan ingested with levels off and on
# (levels_bench --once), counted by callgrind in processNextScan (mesh,
# proofs, Draco, commit; instructions do not depend on the machine's load).
# Prints a Markdown table of the ratios, their median and worst, and the
# ratio of the totals (the ingest of all 16 scans).
#   bench/levels_places.sh        (BUILD_DIR=build POINTS=31000; JOBS=2 runs in parallel)
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
POINTS=${POINTS:-31000}
JOBS=${JOBS:-2}
bench=$BUILD_DIR/bench/levels_bench
command -v valgrind >/dev/null || { echo "levels_places: valgrind is missing (make deps-bench)" >&2; exit 1; }
[ -x "$bench" ] || { echo "levels_places: $bench is missing (make build)" >&2; exit 1; }
places=("" "--x 42 --y 15 --yaw 0" "--x 4 --y 8 --yaw 20" "--x 35 --y 12 --yaw 60"
        "--x 10 --y 10 --yaw 0" "--x 30 --y 5 --yaw 45" "--x 25 --y 25 --yaw 270"
        "--x 15 --y 20 --yaw 300" "--x 20 --y 10 --yaw 90" "--x 8 --y 30 --yaw 180"
        "--x 50 --y 8 --yaw 135" "--x 12 --y 5 --yaw 225" "--x 28 --y 18 --yaw 315"
        "--x 55 --y 22 --yaw 30" "--x 38 --y 26 --yaw 150" "--x 22 --y 28 --yaw 200")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
count() {  # place index, off|on: the instructions into $work/i.mode
  local i=$1 mode=$2
  # shellcheck disable=SC2086  # a place is several arguments
  valgrind --tool=callgrind --toggle-collect='ta::storage::processNextScan*' \
    --callgrind-out-file=/dev/null "$bench" --once "$mode" --points "$POINTS" ${places[$i]} 2>&1 |
    sed -n 's/.*Collected : \([0-9,]*\).*/\1/p' | tr -d , >"$work/$i.$mode"
}
for i in "${!places[@]}"; do
  for mode in off on; do
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n; done
    count "$i" "$mode" &
  done
done
wait
echo "| place (x, y, yaw) | levels off | levels on | on / off |"
echo "| --- | --- | --- | --- |"
for i in "${!places[@]}"; do
  name=${places[$i]:-"the bench scan"}
  name=$(echo "$name" | sed 's/--x \([^ ]*\) --y \([^ ]*\) --yaw \([^ ]*\)/\1, \2, \3/')
  printf '%s %s %s\n' "$name" "$(cat "$work/$i.off")" "$(cat "$work/$i.on")"
done | awk '{
  on = $NF; off = $(NF - 1); $NF = ""; $(NF - 1) = ""; sub(/ +$/, "");
  r = on / off; ratios[NR] = r; total_off += off; total_on += on;
  printf "| %s | %.3fG | %.3fG | %.2f x |\n", $0, off / 1e9, on / 1e9, r
} END {
  n = NR;
  for (a = 2; a <= n; ++a)  # insertion sort: mawk has no asort
    for (b = a; b > 1 && ratios[b - 1] > ratios[b]; --b) { t = ratios[b]; ratios[b] = ratios[b - 1]; ratios[b - 1] = t }
  median = n % 2 ? ratios[(n + 1) / 2] : (ratios[n / 2] + ratios[n / 2 + 1]) / 2;
  printf "\nmedian %.2f x, worst %.2f x, %d of %d within 1.5 x; all %d scans together %.2f x\n",
    median, ratios[n], within(ratios, n), n, n, total_on / total_off
}
function within(r, n,   k, c) { c = 0; for (k = 1; k <= n; ++k) c += r[k] <= 1.5; return c }'
