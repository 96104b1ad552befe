#!/usr/bin/env bash
# Region queries against a yardstick, side by side in one run (issue 22):
#  - nginx (Debian's nginx-light) serving a static file of the size of a
#    typical answer, on the same loopback, with as many workers as atlasd
#    has I/O threads;
#  - atlasd answering GET /v1/submaps?bbox= for random 20 m boxes
#    (bench/region_query.lua) on a 10,000-submap atlas made with the
#    storage API (storage_bench --make-atlas), idle;
#  - the same while its one mesh worker ingests simulated 31k-point scans
#    pushed the whole time.
# wrk with CONNECTIONS connections for each. Prints a Markdown table with
# each figure's ratio to the yardstick; on a shared machine only the ratios
# mean something.
#   bench/region_query_bench.sh      (DURATION=10s CONNECTIONS=16 SCANS=120 by default;
#                                     ATLASD=path runs another build's atlasd)
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
DURATION=${DURATION:-10s}
CONNECTIONS=${CONNECTIONS:-16}
SCANS=${SCANS:-120}
WORK=${WORK:-/tmp/ta-region-bench}
here=$(cd "$(dirname "$0")" && pwd)
atlas=$BUILD_DIR/tools/atlas
for tool in wrk nginx curl; do
  command -v $tool >/dev/null || { echo "region_query_bench: $tool is missing (make deps-bench)" >&2; exit 1; }
done
rm -rf "$WORK"
mkdir -p "$WORK/www"

pid=
nginx_pid=
pusher=
stop_all() {
  [ -n "$pusher" ] && { kill -- -"$pusher" 2>/dev/null || true; }
  for p in $pusher $pid $nginx_pid; do
    kill "$p" 2>/dev/null || true
    wait "$p" 2>/dev/null || true
  done
  pid='' nginx_pid='' pusher=''
}
trap stop_all EXIT

"$BUILD_DIR/bench/storage_bench" --make-atlas "$WORK/region.db" 10000 >/dev/null
"$atlas" simulate --campaign "$SCANS" --out "$WORK/scans" >/dev/null 2>&1
rover=$("$atlas" token create --db "$WORK/region.db" --role rover --name "sim-rover-1@bench-$RANDOM" 2>/dev/null)
"${ATLASD:-$BUILD_DIR/server/atlasd}" --db "$WORK/region.db" --listen 127.0.0.1:0 --log-level warn \
  --allow-anonymous-reads >"$WORK/atlasd.out" 2>"$WORK/atlasd.err" &
pid=$!
url=
for _ in $(seq 100); do
  url=$(sed -n 's/^atlasd listening on \(http:[^ ]*\)$/\1/p' "$WORK/atlasd.out")
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { echo "region_query_bench: atlasd did not start: $(cat "$WORK/atlasd.err")" >&2; exit 1; }

# The yardstick's file: the answer of median size among 101 random boxes.
for i in $(seq 0 100); do
  x=$(awk -v i="$i" 'BEGIN { srand(i + 1); printf "%.2f", rand() * 980 }')
  y=$(awk -v i="$i" 'BEGIN { srand(i + 1001); printf "%.2f", rand() * 980 }')
  curl -s -o "$WORK/answer.$i" "$url/v1/submaps?bbox=$x,$y,$(awk -v a="$x" 'BEGIN{print a+20}'),$(awk -v a="$y" 'BEGIN{print a+20}')&limit=100"
done
median=$(for f in "$WORK"/answer.*; do echo "$(stat -c %s "$f") $f"; done | sort -n | sed -n 51p)
cp "${median#* }" "$WORK/www/region.json"
rm -f "$WORK"/answer.*
bytes=$(stat -c %s "$WORK/www/region.json")

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
cat >"$WORK/nginx.conf" <<EOF
worker_processes 2;
daemon off;
pid $WORK/nginx.pid;
error_log $WORK/nginx.err warn;
events { worker_connections 1024; }
http {
  access_log off;
  keepalive_requests 100000000;
  client_body_temp_path $WORK/tmp; proxy_temp_path $WORK/tmp; fastcgi_temp_path $WORK/tmp;
  uwsgi_temp_path $WORK/tmp; scgi_temp_path $WORK/tmp;
  types { application/json json; }
  server { listen 127.0.0.1:$port; root $WORK/www; }
}
EOF
mkdir -p "$WORK/tmp"
nginx -c "$WORK/nginx.conf" -p "$WORK" &
nginx_pid=$!
for _ in $(seq 50); do curl -sf -o /dev/null "http://127.0.0.1:$port/region.json" && break; sleep 0.1; done

# wrk_figures URL [SCRIPT]: "requests/s p50 p99 non-2xx".
wrk_figures() {
  local target=$1 script=${2:-}
  TA_SIDE_M=1000 wrk -t2 -c"$CONNECTIONS" -d"$DURATION" --latency ${script:+-s "$script"} "$target" >"$WORK/wrk.txt"
  awk '
    /Requests\/sec:/ { rps = $2 }
    /^ +50%/ { p50 = $2 } /^ +99%/ { p99 = $2 }
    /Non-2xx or 3xx responses:/ { bad = $5 }
    END { printf "%.0f %s %s %d\n", rps, p50, p99, bad }
  ' "$WORK/wrk.txt"
}

read -r s_rps s_p50 s_p99 s_bad < <(wrk_figures "http://127.0.0.1:$port/region.json")
read -r a_rps a_p50 a_p99 a_bad < <(wrk_figures "$url" "$here/region_query.lua")
# In a process group of its own, so that stopping it stops its `atlas push`.
setsid "$here/../tools/push_campaign.sh" "$WORK/scans" "$url" "$rover" >"$WORK/push.txt" 2>&1 &
pusher=$!
submaps() { curl -s "$url/metrics" | awk '/^ta_atlas_submaps /{ print $2 }'; }
queued() { curl -s "$url/metrics" | awk '/^ta_atlas_scans\{status="queued"\}/{ q = $2 } END { print q + 0 }'; }
sleep 2  # the first scans are in and meshing
before=$(submaps)
read -r l_rps l_p50 l_p99 l_bad < <(wrk_figures "$url" "$here/region_query.lua")
meshed=$(($(submaps) - before))
left=$(queued)
kill -- -"$pusher" 2>/dev/null || true
wait "$pusher" 2>/dev/null || true
pusher=

echo "## Region queries beside a static file (wrk -t2 -c$CONNECTIONS -d$DURATION; $bytes-byte answer)"
echo
echo "| server | requests/s | x nginx | p50 | p99 | non-2xx |"
echo "| --- | ---: | ---: | ---: | ---: | ---: |"
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
echo "| nginx-light, the static file | $s_rps | 1.00 | $s_p50 | $s_p99 | $s_bad |"
echo "| atlasd, random 20 m boxes, idle | $a_rps | $(ratio "$a_rps" "$s_rps") | $a_p50 | $a_p99 | $a_bad |"
echo "| atlasd, the same while one mesh worker ingests | $l_rps | $(ratio "$l_rps" "$s_rps") | $l_p50 | $l_p99 | $l_bad |"
echo
echo "(loaded over idle: $(ratio "$l_rps" "$a_rps"); $meshed scans meshed during the loaded run, $left still queued at its end)"
