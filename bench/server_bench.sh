#!/usr/bin/env bash
# The server under load, on loopback (`make bench` runs it; needs wrk):
#  1. region queries per second and p50/p99 latency with wrk on a
#     10,000-submap atlas, beside nginx serving a file of the same size, alone
#     and while scans are being pushed and meshed (bench/region_query_bench.sh);
#  2. ingest throughput over HTTP: scans per minute of 31k- and 500k-point
#     simulated scans, pushed as a rover does and meshed by atlasd's pool;
#  3. a lawful client's latency under the slow-client attack of issue 20
#     (bench/slow_clients.py).
#   bench/server_bench.sh            (DURATION=10s CONNECTIONS=16 by default)
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
DURATION=${DURATION:-10s}
CONNECTIONS=${CONNECTIONS:-16}
WORK=${WORK:-/tmp/ta-server-bench}
here=$(cd "$(dirname "$0")" && pwd)
atlas=$BUILD_DIR/tools/atlas
command -v wrk >/dev/null || { echo "server_bench: wrk is missing (make deps-bench)" >&2; exit 1; }
rm -rf "$WORK"
mkdir -p "$WORK"

pid=
stop_server() { [ -n "$pid" ] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null; pid=; }
trap stop_server EXIT
# start_server DB [atlasd options...]: sets pid, url and rover (a token of
# the simulator's rover); reads need no token (loopback, as `make run`).
start_server() {
  local db=$1
  shift
  rover=$("$atlas" token create --db "$db" --role rover --name "sim-rover-1@bench-$RANDOM$RANDOM" 2>/dev/null)
  "$BUILD_DIR/server/atlasd" --db "$db" --listen 127.0.0.1:0 --log-level warn --allow-anonymous-reads "$@" \
    >"$WORK/atlasd.out" 2>"$WORK/atlasd.err" &
  pid=$!
  for _ in $(seq 100); do
    url=$(sed -n 's/^atlasd listening on \(http:[^ ]*\)$/\1/p' "$WORK/atlasd.out")
    [ -n "$url" ] && return 0
    sleep 0.1
  done
  echo "server_bench: atlasd did not start: $(cat "$WORK/atlasd.err")" >&2
  exit 1
}

# 1. Region queries beside a static-file yardstick, in one run of their own.
BUILD_DIR=$BUILD_DIR DURATION=$DURATION CONNECTIONS=$CONNECTIONS "$here/region_query_bench.sh"
"$atlas" simulate --campaign 20 --out "$WORK/scans31k" >/dev/null 2>&1
echo
echo "## Ingest over HTTP (push, then wait for every submap; default mesh workers)"
echo
echo "| scans | points each | result |"
echo "| ---: | ---: | --- |"
start_server "$WORK/ingest31k.db"
echo "| 20 | 31k | $("$here/../tools/push_campaign.sh" "$WORK/scans31k" "$url" "$rover" | tail -n 1) |"
stop_server
"$atlas" simulate --campaign 4 --points 500000 --out "$WORK/scans500k" >/dev/null 2>&1
start_server "$WORK/ingest500k.db"
echo "| 4 | 500k | $("$here/../tools/push_campaign.sh" "$WORK/scans500k" "$url" "$rover" | tail -n 1) |"
stop_server

echo
echo "## A lawful client under 320 hostile connections (bench/slow_clients.py, default limits)"
echo
python3 "$here/slow_clients.py" "$BUILD_DIR" 20
rm -rf "$WORK"
