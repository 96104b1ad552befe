#!/usr/bin/env bash
# The README's examples for pushing scans, reading the atlas and GIS tools,
# run as written (in one shell, in order, as a reader would paste them)
# against an atlasd that needs tokens: every variable is set before it is
# used (set -u), every curl succeeds (curl -f), push_campaign.sh meshes the
# folder with a rover token, and the README's ogrinfo line lists every
# submap. Only the host and port, the binaries' paths and SCAN-UUID change.
#   usage: readme_test.sh SOURCE_DIR ATLAS_TOOL ATLASD
set -euo pipefail
src=$(realpath "$1")
atlas=$(realpath "$2")
atlasd=$(realpath "$3")
command -v ogrinfo >/dev/null || { echo "ogrinfo not found: make deps installs gdal-bin"; exit 1; }

work=$(mktemp -d)
pid=
cleanup() {
  if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# The ```sh block that follows the README heading $1.
block() {
  awk -v heading="$1" '
    $0 == heading { found = 1; next }
    found && /^```sh$/ { inside = 1; next }
    inside && /^```$/ { exit }
    inside { print }
  ' "$src/README.md"
}

"$atlas" simulate --campaign 3 --points 3000 --threads 1 --out "$work/demo" >/dev/null 2>&1
"$atlasd" --db "$work/atlas.db" --listen 127.0.0.1:0 --mesh-workers 1 >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 100); do grep -q listening "$work/out" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$work/out" | head -n 1)
[ -n "$url" ] || { echo "atlasd did not start:"; cat "$work/err"; exit 1; }
scan_id=$(sed -n 's/^ *"scan_id": *"\([^"]*\)".*/\1/p' "$work/demo/scan_000.json")

script=$work/readme.sh
{
  echo 'set -euo pipefail'
  # push_campaign.sh runs the atlas under test.
  echo "export ATLAS='$atlas'"
  # A refused request fails the script, as it would fail the reader.
  echo 'curl() { command curl -fsS "$@"; }'
  echo "ogrinfo() { command ogrinfo \"\$@\" | tee -a '$work/ogrinfo.txt'; }"
  for heading in '#### Pushing scans (rovers)' '#### Reading the atlas (operators)' \
    '#### GIS tools: OGC API – Features'; do
    text=$(block "$heading")
    [ -n "$text" ] || { echo "README: no sh block after '$heading'" >&2; exit 1; }
    printf '%s\n' "$text"
  done
} | sed -e "s|http://127.0.0.1:8080|$url|g" -e "s|build/tools/atlas |$atlas |g" \
    -e "s|tools/push_campaign.sh|$src/tools/push_campaign.sh|g" -e "s|SCAN-UUID|$scan_id|g" >"$script"

fail=0
if ! (cd "$work" && bash "$script" >"$work/run.txt" 2>&1); then
  echo "FAILED: the README's examples, run as written:"
  cat "$work/run.txt"
  fail=1
else
  echo "ok: the README's push, read and OGC examples run as written against an atlasd that needs tokens"
fi
if grep -q "Feature Count: 3" "$work/ogrinfo.txt" 2>/dev/null; then
  echo "ok: the README's ogrinfo line lists the 3 submaps with a token"
else
  echo "FAILED: the README's ogrinfo line did not list the 3 submaps"
  cat "$work/ogrinfo.txt" 2>/dev/null || true
  fail=1
fi
# The same ogrinfo without the header is refused: the token is what made it work.
if ogrinfo -ro -al -so "OAPIF:$url/v1/ogc" 2>&1 | grep -q "Feature Count: 3"; then
  echo "FAILED: ogrinfo read the atlas without a token"
  fail=1
else
  echo "ok: without GDAL_HTTP_HEADERS ogrinfo cannot read an atlas that needs tokens"
fi
exit "$fail"
