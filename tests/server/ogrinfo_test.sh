#!/usr/bin/env bash
# GDAL's OAPIF driver (ogrinfo, Debian's gdal-bin) reads an atlas through
# atlasd's OGC API - Features pages: 12 simulated submaps on a loopback port,
# the layer with its count and typed fields, every feature through the next
# links (GDAL's pages are 10), and a spatial filter sent as bbox, against
# the server's own answer.
#   usage: ogrinfo_test.sh ATLAS_TOOL ATLASD
set -euo pipefail
atlas=$1
atlasd=$2
command -v ogrinfo >/dev/null || { echo "ogrinfo not found: make deps installs gdal-bin"; exit 1; }

work=$(mktemp -d)
pid=
cleanup() {
  if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

"$atlas" simulate --campaign 12 --points 4000 --threads 1 --out "$work/scans" >/dev/null 2>&1
"$atlas" ingest "$work/scans" --db "$work/a.db" >/dev/null 2>&1
"$atlasd" --db "$work/a.db" --listen 127.0.0.1:0 --allow-anonymous-reads >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 100); do grep -q listening "$work/out" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$work/out" | head -n 1)
[ -n "$url" ] || { echo "atlasd did not start:"; cat "$work/err"; exit 1; }

fail=0
check() {  # check NAME COMMAND...: runs it, reports, counts failures
  local name=$1; shift
  if "$@"; then echo "ok: $name"; else echo "FAILED: $name"; fail=$((fail + 1)); fi
}

summary=$(ogrinfo -ro -al -so "OAPIF:$url/v1/ogc" 2>&1)
check "the layer is listed with all 12 features" grep -q "Feature Count: 12" <<<"$summary"
check "the fields are typed" grep -q "captured_at: DateTime" <<<"$summary"
check "the polygons are read" grep -q "Geometry: Polygon" <<<"$summary"

features=$(ogrinfo -ro -al -q "OAPIF:$url/v1/ogc" 2>&1 | grep -c '^OGRFeature' || true)
check "all 12 features arrive through the next links ($features)" test "$features" = 12

want=$(curl -s "$url/v1/ogc/collections/submaps/items?bbox=0,0,20,20&limit=100" | grep -o '"numberReturned":[0-9]*' | cut -d: -f2)
got=$(ogrinfo -ro -al -q -spat 0 0 20 20 "OAPIF:$url/v1/ogc" 2>&1 | grep -c '^OGRFeature' || true)
check "a spatial filter gets the server's bbox answer ($got of $want)" test "$got" = "$want"

if [ "$fail" -ne 0 ]; then echo "$summary"; exit 1; fi
