#!/bin/sh
# The CPU ray caster against the GL renderer (make bench): whole
# algsurf-render processes of one frame with antialiasing, --backend
# cpu-fast and --backend egl taking turns, the median of N runs of each
# (after one untimed run of each, which fills the shader caches); CSV on
# stdout: surface, degree, size, the two medians (wall seconds) and their
# ratio. On a machine without a GPU, GL is llvmpipe.
#   sh tools/bench_caster.sh BUILD_DIR [SIZE] [N]
set -eu
build=${1:-build}
size=${2:-512}
n=${3:-5}
render=$build/algsurf-render
[ -x "$render" ] || { echo "bench_caster: build $render first" >&2; exit 1; }
command -v /usr/bin/time >/dev/null 2>&1 ||
    { echo "bench_caster: GNU time is missing (make deps installs time)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM

# wall seconds of one run: "once BACKEND FILE"
once() {
    /usr/bin/time -f "%e" -o "$tmp/t" "$render" "$2" --backend "$1" \
        --size "${size}x$size" -o "$tmp/out.png" >/dev/null 2>"$tmp/err" ||
        { cat "$tmp/err" >&2; echo "bench_caster: $2 with $1 failed" >&2; exit 1; }
    cat "$tmp/t"
}

median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "surface,degree,size,cpu_fast_s,gl_s,ratio"
for sd in sphere:2 kummer:4 barth6:6 chmutov8:8 barth10:10 chmutov12:12 \
    sarti12:12 chmutov16:16; do
    f=surfaces/${sd%%:*}.surf
    once cpu-fast "$f" >/dev/null
    once egl "$f" >/dev/null
    : >"$tmp/a"
    : >"$tmp/b"
    i=0
    while [ "$i" -lt "$n" ]; do
        once cpu-fast "$f" >>"$tmp/a"
        once egl "$f" >>"$tmp/b"
        i=$((i + 1))
    done
    a=$(median <"$tmp/a")
    b=$(median <"$tmp/b")
    awk -v s="${sd%%:*}" -v d="${sd##*:}" -v z="$size" -v a="$a" -v b="$b" \
        'BEGIN { printf "%s,%s,%s,%.3f,%.3f,%.2f\n", s, d, z, a, b, a / b }'
done
