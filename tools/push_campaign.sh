#!/usr/bin/env bash
# Pushes every scan of a campaign folder (scan_NNN.ply + scan_NNN.json, as
# `atlas simulate` writes them) to a running atlasd over HTTP with `atlas
# push`, the rover's client (queued, sent, retried, followed until each scan
# is stored or failed), through an outbox of its own for the run, so that
# every run pushes the whole folder, to whichever server (the benchmarks
# push one folder to several). Prints retries and failures, then one
# summary line; exits 1 if a scan was refused or failed.
#   tools/push_campaign.sh DIR URL [TOKEN [READ_TOKEN]]
# TOKEN pushes (a rover's or an admin's) and, a rover's reading its own
# scans, follows them too; READ_TOKEN is accepted for older callers and not
# needed. The `atlas` run is $ATLAS, else the build folder's
# (BUILD_DIR, default build).
set -euo pipefail
dir=$1
url=$2
token=${3:-${ATLAS_TOKEN:-}}
here=$(cd "$(dirname "$0")" && pwd)
atlas=${ATLAS:-$here/../${BUILD_DIR:-build}/tools/atlas}
[ -x "$atlas" ] || { echo "push_campaign.sh: no atlas at $atlas (build it, or set ATLAS)" >&2; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s.%N)
n=0
status=0
# The token goes through the environment, not the command line (ps shows that).
ATLAS_TOKEN=$token "$atlas" push "$dir" --url "$url" --outbox "$tmp/outbox.sqlite" >"$tmp/out" 2>&1 ||
  status=$?
while IFS= read -r line; do
  case $line in
    queued*) n=$((n + 1)) ;;
    accepted* | stored* | outbox*) ;;
    *) echo "$line" >&2 ;;
  esac
done <"$tmp/out"
end=$(date +%s.%N)
awk -v n="$n" -v s="$start" -v e="$end" 'BEGIN {
  printf "pushed %d scans; all meshed after %.1f s: %.1f scans/min\n", n, e - s, n * 60 / (e - s) }'
exit "$status"
