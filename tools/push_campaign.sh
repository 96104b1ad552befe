#!/usr/bin/env bash
# Pushes every scan of a campaign folder (scan_NNN.ply + scan_NNN.json, as
# `atlas simulate` writes them) to a running atlasd over HTTP, the way a
# rover does, then waits until each is meshed. Prints one line per scan and
# a summary; exits 1 if a push was refused or a scan failed.
#   tools/push_campaign.sh DIR URL [TOKEN [READ_TOKEN]]
# TOKEN pushes (a rover's or an admin's); READ_TOKEN (default TOKEN) asks
# for each scan's status, which a rover token may not read.
set -euo pipefail
dir=$1
url=$2
token=${3:-${ATLAS_TOKEN:-}}
read_token=${4:-$token}
auth=()
[ -n "$token" ] && auth=(-H "Authorization: Bearer $token")
read_auth=()
[ -n "$read_token" ] && read_auth=(-H "Authorization: Bearer $read_token")

ids=()
failed=0
start=$(date +%s.%N)
for ply in "$dir"/scan_*.ply; do
  meta=${ply%.ply}.json
  id=$(sed -n 's/^ *"scan_id": *"\([^"]*\)".*/\1/p' "$meta" | head -n 1)
  # A 503 (the meshing queue is full) is retried after the time it asks for.
  while true; do
    code=$(curl -sS -o /tmp/push.$$ -D /tmp/push.$$.h -w '%{http_code}' -X PUT "${auth[@]}" \
      -F "meta=@$meta;type=application/json" -F "points=@$ply;type=application/octet-stream" \
      "$url/v1/scans/$id")
    if [ "$code" = 503 ]; then
      sleep "$(sed -n 's/^[Rr]etry-[Aa]fter: *\([0-9]*\).*/\1/p' /tmp/push.$$.h | head -n 1)"
      continue
    fi
    break
  done
  if [ "$code" != 202 ]; then
    echo "push $(basename "$ply"): HTTP $code $(cat /tmp/push.$$)" >&2
    failed=1
    continue
  fi
  ids+=("$id")
done
pushed=$(date +%s.%N)
for id in "${ids[@]}"; do
  while true; do
    status=$(curl -sS "${read_auth[@]}" "$url/v1/scans/$id?wait_ms=30000" | sed -n 's/.*"status":"\([a-z]*\)".*/\1/p')
    case $status in
      done) break ;;
      failed) echo "scan $id failed" >&2; failed=1; break ;;
      queued|processing) ;;
      *) echo "scan $id: unexpected answer" >&2; failed=1; break ;;
    esac
  done
done
end=$(date +%s.%N)
rm -f /tmp/push.$$ /tmp/push.$$.h
awk -v n=${#ids[@]} -v s="$start" -v p="$pushed" -v e="$end" 'BEGIN {
  printf "pushed %d scans in %.1f s; all meshed after %.1f s: %.1f scans/min\n", n, p - s, e - s, n * 60 / (e - s) }'
exit $failed
