#!/usr/bin/env bash
# `make run`: start atlasd on the embedded default atlas. An empty atlas is
# first seeded the way a rover team would: the simulator's site DEM is
# loaded through PUT /v1/dem and a demo campaign is pushed scan by scan
# through PUT /v1/scans/{id} by `atlas push` (the rover's client, through
# tools/push_campaign.sh), with demo tokens made for the purpose.
# Called by the Makefile after the build.
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
DB=${DB:-atlas.db}
LISTEN=${LISTEN:-127.0.0.1:8080}
DEMO_DIR=${DEMO_DIR:-demo}
atlas=$BUILD_DIR/tools/atlas
here=$(cd "$(dirname "$0")" && pwd)
host=${LISTEN%:*}
port=${LISTEN##*:}
url=http://$host:$port

if [ ! -f "$DEMO_DIR/manifest.json" ]; then
  echo "make run: simulating the demo campaign into $DEMO_DIR/ (91 scans and the site DEM)"
  "$atlas" simulate --campaign 91 --dem --out "$DEMO_DIR"
fi

# The demo's tokens, made once per atlas. The atlas keeps only their hashes,
# so they are written beside it (mode 600) to be shown again on every run;
# a real deployment makes its tokens with `atlas token create` and keeps none.
tokens=$DB.demo-tokens
if [ ! -f "$tokens" ]; then
  stamp=$(date +%Y%m%dT%H%M%S)
  # Plain assignments, so that a failed `token create` stops the script.
  new_admin=$("$atlas" token create --db "$DB" --role admin --name "demo-admin@$stamp" 2>/dev/null)
  new_operator=$("$atlas" token create --db "$DB" --role operator --name "demo-operator@$stamp" 2>/dev/null)
  # The simulator's scans come from rover sim-rover-1.
  new_rover=$("$atlas" token create --db "$DB" --role rover --name "sim-rover-1@$stamp" 2>/dev/null)
  (
    umask 077
    printf 'admin=%s\noperator=%s\nrover=%s\n' "$new_admin" "$new_operator" "$new_rover" >"$tokens.new"
  )
  mv "$tokens.new" "$tokens"
fi
admin=$(sed -n 's/^admin=//p' "$tokens")
operator=$(sed -n 's/^operator=//p' "$tokens")
rover=$(sed -n 's/^rover=//p' "$tokens")

# A demo on the loopback interface answers reads without a token too;
# anywhere else reads need the operator's token.
anonymous=()
case "$host" in
  127.0.0.1|localhost|"[::1]") anonymous=(--allow-anonymous-reads) ;;
esac

# An atlas makes no levels of detail unless asked (README, "Levels of
# detail"): the demo asks for the default three before its first scan, so
# that the tileset's inner tiles show them.
if "$atlas" info --db "$DB" | grep -qx 'scans: 0'; then
  "$atlas" levels set --db "$DB" --max-errors-m 0.05,0.2,1 >/dev/null
fi

"$BUILD_DIR/server/atlasd" --db "$DB" --listen "$LISTEN" "${anonymous[@]}" &
server=$!
# Ctrl-C reaches atlasd too (same process group); wait for its clean exit.
trap 'wait "$server"; exit $?' INT TERM
for _ in $(seq 100); do
  curl -fsS "$url/healthz" >/dev/null 2>&1 && break
  kill -0 "$server" 2>/dev/null || { echo "make run: atlasd did not start (is $LISTEN taken?)" >&2; exit 1; }
  sleep 0.1
done

# Seed an atlas that holds no scans (or whose seeding was interrupted: the
# marker stays until it finishes; a repeated push is answered as the first).
if [ -f "$DB.seeding" ] || "$atlas" info --db "$DB" | grep -qx 'scans: 0'; then
  touch "$DB.seeding"
  echo "make run: loading the site DEM (PUT /v1/dem) and pushing the demo campaign (atlas push: PUT /v1/scans/{id}, 91 scans)"
  echo "make run: open $url/ to watch the scans arrive in the web viewer"
  curl -fsS -X PUT -H "Authorization: Bearer $admin" -H "Content-Type: text/plain" \
    --data-binary "@$DEMO_DIR/dem.asc" "$url/v1/dem?source=simulator" >/dev/null
  ATLAS=$atlas "$here/push_campaign.sh" "$DEMO_DIR" "$url" "$rover"
  rm -f "$DB.seeding"
fi

cat <<MSG

  terrain-atlas is serving $DB at $url   (API: $url/openapi.json)
    web viewer:     $url/   (paste the operator token to sign in; on loopback none is needed)
    3D Tiles:       $url/v1/tiles/tileset.json   (the site's terrain; the viewer draws it)
    admin token:    $admin
    operator token: $operator
    rover token:    $rover   (pushes scans of rover sim-rover-1)
    (kept in $tokens; more with: $atlas token create --help)

  Try:
    curl -H "Authorization: Bearer $operator" $url/v1/atlas
    curl -H "Authorization: Bearer $operator" '$url/v1/submaps?bbox=0,0,20,30&limit=5'
    curl -H "Authorization: Bearer $operator" '$url/v1/elevation?x=12&y=8'
  Metrics: $url/metrics    GIS: $url/v1/ogc    Stop with Ctrl-C.

MSG
wait "$server"
