#!/usr/bin/env bash
# `make bench`: run every benchmark program and print its figures.
# Record the figures with this command in docs/BENCHMARKS.md.
set -euo pipefail
BUILD_DIR=${BUILD_DIR:-build}
if [ -n "${SANITIZE:-}" ] && [ "${SANITIZE}" != 0 ]; then
  echo "bench: refusing to benchmark a sanitizer build" >&2
  exit 2
fi
found=0
for b in "$BUILD_DIR"/bench/*_bench; do
  [ -x "$b" ] || continue
  found=1
  echo "== $(basename "$b")"
  "$b"
done
[ "$found" = 1 ] || { echo "bench: no benchmark programs in $BUILD_DIR/bench" >&2; exit 1; }
echo "== server_bench.sh"
BUILD_DIR=$BUILD_DIR "$(dirname "$0")/server_bench.sh"
