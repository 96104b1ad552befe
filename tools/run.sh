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

host=${LISTEN%:*}
port=${LISTEN##*:}
cat <<MSG

  terrain-atlas is starting on $DB
    health:     curl http://$host:$port/healthz
    demo scans: $DEMO_DIR/ (PLY + sidecar JSON per scan, manifest.json, dem.asc, classes.asc)
    simulate:   $BUILD_DIR/tools/atlas simulate --help
    mesh one:   $BUILD_DIR/tools/atlas mesh $DEMO_DIR/scan_000.ply --sidecar $DEMO_DIR/scan_000.json -o /tmp/mesh.ply --stats /tmp/stats.json
  Stop with Ctrl-C.

MSG
exec "$BUILD_DIR/server/atlasd" --db "$DB" --listen "$LISTEN"
