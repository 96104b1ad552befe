#!/usr/bin/env bash
# `make run`: start atlasd on the embedded default atlas, with a simulated
# demo campaign beside it. Called by the Makefile after the build.
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
DB=${DB:-atlas.db}
LISTEN=${LISTEN:-127.0.0.1:8080}
DEMO_DIR=${DEMO_DIR:-demo}

if [ ! -f "$DEMO_DIR/manifest.json" ]; then
  echo "make run: simulating the demo campaign into $DEMO_DIR/ (91 scans and the site DEM)"
  "$BUILD_DIR/tools/atlas" simulate --campaign 91 --dem --out "$DEMO_DIR"
fi

# Seed an atlas that holds no scans (or whose seeding was interrupted: the
# marker stays until it finishes; ingest skips what is already there).
if [ ! -f "$DB" ] || [ -f "$DB.seeding" ] || "$BUILD_DIR/tools/atlas" info --db "$DB" | grep -qx 'scans: 0'; then
  echo "make run: seeding $DB with the demo campaign (meshing 91 scans into submaps, and the DEM)"
  touch "$DB.seeding"
  "$BUILD_DIR/tools/atlas" ingest "$DEMO_DIR" --db "$DB" | tail -n 1
  "$BUILD_DIR/tools/atlas" dem import "$DEMO_DIR/dem.asc" --db "$DB"
  rm -f "$DB.seeding"
fi

host=${LISTEN%:*}
port=${LISTEN##*:}
# A demo on the loopback interface answers reads without a token, so the
# curl lines below work as printed; anywhere else reads need one.
anonymous=()
reads="reads need a token: $BUILD_DIR/tools/atlas token create --db $DB --role operator --name ops"
case "$host" in
  127.0.0.1|localhost|"[::1]")
    anonymous=(--allow-anonymous-reads)
    reads="anonymous reads are on (loopback only); writes need a token (atlas token create --help)"
    ;;
esac
cat <<MSG

  terrain-atlas is starting on $DB
    health:     curl http://$host:$port/healthz
    the atlas:  curl http://$host:$port/v1/atlas      ($reads)
    demo scans: $DEMO_DIR/ (PLY + sidecar JSON per scan, manifest.json, dem.asc, classes.asc)
    simulate:   $BUILD_DIR/tools/atlas simulate --help
    mesh one:   $BUILD_DIR/tools/atlas mesh $DEMO_DIR/scan_000.ply --sidecar $DEMO_DIR/scan_000.json -o /tmp/mesh.ply --stats /tmp/stats.json
    the atlas:  $BUILD_DIR/tools/atlas check --db $DB      (ingest more: atlas ingest DIR --db $DB)
  Stop with Ctrl-C.

MSG
exec "$BUILD_DIR/server/atlasd" --db "$DB" --listen "$LISTEN" "${anonymous[@]}"
