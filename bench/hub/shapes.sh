#!/bin/sh
# The issue 11 measurement set: load shapes 1-5 (hub vs the relay in the same run), shapes
# 3 and 4 again with every port at its own phase (--spread), the variants (fusion,
# recorder, one WebSocket client) at shape 2, 100 idle trackers (CPU) and the SIGTERM time
# with 100 idle trackers, for one or more motionhub binaries, as markdown on stdout (the
# exact commands and load averages with it).
#
#   bench/hub/shapes.sh [-r RUNS] [-s SECONDS] [-b BENCH] HUB [HUB...]
#
# Defaults: 3 runs, 8 s per measurement, BENCH = build/bench/hub/bench_hub_latency next
# to this source tree. About 30 s per shape, run and binary on the 2-core VM (about 17
# minutes for one binary with the defaults); keep the machine otherwise quiet.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
runs=3
seconds=8
bench="$here/../../build/bench/hub/bench_hub_latency"
while getopts r:s:b: opt; do
  case $opt in
    r) runs=$OPTARG ;;
    s) seconds=$OPTARG ;;
    b) bench=$OPTARG ;;
    *) echo "usage: $0 [-r RUNS] [-s SECONDS] [-b BENCH] HUB [HUB...]" >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { echo "usage: $0 [-r RUNS] [-s SECONDS] [-b BENCH] HUB [HUB...]" >&2; exit 2; }
hubs=""
for h in "$@"; do hubs="$hubs --hub $h"; done

echo "# bench/hub/shapes.sh $(date -u +%Y-%m-%dT%H:%M:%SZ)"
echo
echo "host: $(nproc) cores, $(uname -r); load average at start: $(cat /proc/loadavg)"
for shape in 1 2 3 4 5; do
  echo
  echo "## shape $shape"
  echo
  # shellcheck disable=SC2086
  "$bench" --shape "$shape" --runs "$runs" --seconds "$seconds" $hubs
done
for shape in 3 4; do
  echo
  echo "## shape $shape, every port at its own phase of the tick (--spread)"
  echo
  # shellcheck disable=SC2086
  "$bench" --shape "$shape" --spread --runs "$runs" --seconds "$seconds" $hubs
done
echo
echo "## variants at shape 2: fusion, recorder, one WebSocket client"
echo
# shellcheck disable=SC2086
"$bench" --shape 2 --fusion --recorder --ws-client --runs "$runs" --seconds "$seconds" $hubs
echo
echo "## 100 idle mmh-osc trackers"
echo
# shellcheck disable=SC2086
"$bench" --idle-trackers 100 --runs "$runs" --seconds "$seconds" $hubs
for h in "$@"; do
  case $h in io:*) continue ;; esac  # stop_bench.py runs a binary as it is
  echo
  echo "## SIGTERM with 100 idle trackers: $h"
  echo
  "$here/stop_bench.py" --trackers 100 --runs 5 --binary "$h"
done
echo
echo "load average at end: $(cat /proc/loadavg)"
