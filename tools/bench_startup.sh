#!/bin/sh
# Start-up (make bench): whole algsurf-render processes drawing the unit
# sphere (surfaces/sphere.surf) at 64x64 with warm caches, with the
# default back end and through EGL, taking turns; medians of N (11) runs
# each, after one untimed run of each (which fills the shader caches):
# wall time from date's nanoseconds, CPU time (user + system, GNU time,
# 10 ms steps). CSV on stdout (tools/bench.sh keeps it as
# bench/out/startup.csv).
#   sh tools/bench_startup.sh BUILD_DIR [N]
set -eu
build=${1:-build}
n=${2:-11}
render=$build/algsurf-render
[ -x "$render" ] || { echo "bench_startup: build $render first" >&2; exit 1; }
command -v /usr/bin/time >/dev/null 2>&1 ||
    { echo "bench_startup: GNU time is missing (make deps installs time)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM

# "wall cpu" of one run: "once BACKEND"
once() {
    t0=$(date +%s%N)
    /usr/bin/time -f "%U %S" -o "$tmp/t" "$render" surfaces/sphere.surf \
        --backend "$1" --size 64x64 -o "$tmp/out.png" >/dev/null 2>"$tmp/err" ||
        { cat "$tmp/err" >&2; echo "bench_startup: the $1 back end failed" >&2; exit 1; }
    t1=$(date +%s%N)
    awk -v ns=$((t1 - t0)) '{ printf "%.4f %.3f\n", ns / 1e9, $1 + $2 }' "$tmp/t"
}

median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

once auto >/dev/null
once egl >/dev/null
: >"$tmp/auto"
: >"$tmp/egl"
i=0
while [ "$i" -lt "$n" ]; do
    once auto >>"$tmp/auto"
    once egl >>"$tmp/egl"
    i=$((i + 1))
done
echo "backend,size,runs,wall_s,cpu_s"
for b in auto egl; do
    echo "$b,64,$n,$(cut -d' ' -f1 "$tmp/$b" | median),$(cut -d' ' -f2 "$tmp/$b" | median)"
done
