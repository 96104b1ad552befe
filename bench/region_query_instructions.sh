#!/usr/bin/env bash
# Instructions atlasd spends on one region query (GET /v1/submaps, a 20 m
# box on a 10,000-submap atlas), counted by callgrind, so the figure does
# not depend on the machine's load: atlasd under callgrind answers 50 boxes
# once (warming what it keeps), then either nothing more or the same 50
# boxes REPEAT more times over one keep-alive connection; the difference of
# the two totals over the extra queries is the cost of one query.
#   bench/region_query_instructions.sh   (REPEAT=4; ATLASD=path for another build)
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
REPEAT=${REPEAT:-4}
WORK=${WORK:-/tmp/ta-region-instructions}
atlasd=${ATLASD:-$BUILD_DIR/server/atlasd}
command -v valgrind >/dev/null || { echo "region_query_instructions: valgrind is missing" >&2; exit 1; }
rm -rf "$WORK"
mkdir -p "$WORK"
"$BUILD_DIR/bench/storage_bench" --make-atlas "$WORK/region.db" 10000 >/dev/null

urls=()
for i in $(seq 0 49); do
  read -r x y < <(awk -v i="$i" 'BEGIN { srand(i + 7); printf "%.2f %.2f\n", rand() * 980, rand() * 980 }')
  urls+=("/v1/submaps?bbox=$x,$y,$(awk -v a="$x" 'BEGIN { print a + 20 }'),$(awk -v a="$y" 'BEGIN { print a + 20 }')&limit=100")
done

# total_instructions ROUNDS: atlasd's instruction count for 50 x ROUNDS queries.
total_instructions() {
  local rounds=$1
  valgrind --tool=callgrind --callgrind-out-file="$WORK/cg.$rounds" "$atlasd" --db "$WORK/region.db" \
    --listen 127.0.0.1:0 --log-level warn --allow-anonymous-reads >"$WORK/out.$rounds" 2>"$WORK/err.$rounds" &
  local pid=$! url=
  for _ in $(seq 600); do
    url=$(sed -n 's/^atlasd listening on \(http:[^ ]*\)$/\1/p' "$WORK/out.$rounds")
    [ -n "$url" ] && break
    sleep 0.1
  done
  [ -n "$url" ] || { echo "region_query_instructions: atlasd did not start" >&2; kill "$pid"; exit 1; }
  local args=()
  for _ in $(seq "$rounds"); do
    for u in "${urls[@]}"; do args+=(-o /dev/null "$url$u"); done
  done
  curl -sf "${args[@]}"
  kill -TERM "$pid"
  wait "$pid" || true
  awk '/^summary:/ { print $2 }' "$WORK/cg.$rounds"
}

once=$(total_instructions 1)
more=$(total_instructions $((1 + REPEAT)))
awk -v a="$once" -v b="$more" -v n=$((50 * REPEAT)) \
  'BEGIN { printf "%.0f instructions a region query (%d queries: %d - %d)\n", (b - a) / n, n, b, a }'
