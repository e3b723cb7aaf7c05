#!/bin/sh
# Cold first frames (make bench): whole algsurf-render processes that must
# compile every shader program (--backend egl; one row also with the
# default back end, --backend auto), timed with GNU time (wall, and CPU as
# user + system of all threads), medians of RUNS (3) runs, two ways:
#   empty   Mesa's disk shader cache on but empty and an empty program
#           cache (a fresh XDG_CACHE_HOME each run): a new user's first
#           picture, and what the cold-compile targets are set for;
#   off     both caches switched off (ALGSURF_NO_CACHE=1,
#           MESA_SHADER_CACHE_DISABLE=true): nothing can be kept at all.
# With a second build directory the runs of the two builds alternate, so
# that both see the same load. CSV on stdout (tools/bench.sh keeps it as
# bench/out/cold.csv and .md).
#
#   sh tools/bench_cold.sh BUILD_DIR [OTHER_BUILD_DIR]   QUICK=1: one run
set -eu
build=${1:-build}
other=${2:-}
runs=${RUNS:-3}
[ "${QUICK:-0}" = 1 ] && runs=1
command -v /usr/bin/time >/dev/null 2>&1 ||
    { echo "bench_cold: GNU time is missing (make deps installs time)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/bench-sweep" surface 32 > "$tmp/t32.surf"
"$build/bench-sweep" surface 8 > "$tmp/t8.surf"

# one BUILD CACHES SURFACE SIZE OPTIONS...: "wall cpu" of one cold process
one() {
    b=$1 caches=$2 surf=$3 size=$4
    shift 4
    rm -rf "$tmp/xdg"
    mkdir "$tmp/xdg"
    off=
    [ "$caches" = off ] && off="ALGSURF_NO_CACHE=1 MESA_SHADER_CACHE_DISABLE=true"
    # shellcheck disable=SC2086 # $off: words on purpose
    XDG_CACHE_HOME="$tmp/xdg" /usr/bin/time -f "%e %U %S" -o "$tmp/time" \
        env $off "$b/algsurf-render" "$surf" --backend egl --size "${size}x$size" "$@" \
        -o "$tmp/out.png" > /dev/null 2> "$tmp/err" ||
        { cat "$tmp/err" >&2; echo "bench_cold: $b/algsurf-render $surf failed" >&2; exit 1; }
    awk '{ printf "%.2f %.2f\n", $1, $2 + $3 }' "$tmp/time"
}

# median of the numbers on stdin
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

# row NAME CACHES SURFACE SIZE OPTIONS...: a CSV row of medians
row() {
    name=$1 caches=$2 surf=$3 size=$4
    shift 4
    : > "$tmp/a"
    : > "$tmp/b"
    i=0
    while [ $i -lt "$runs" ]; do
        one "$build" "$caches" "$surf" "$size" "$@" >> "$tmp/a"
        [ -n "$other" ] && one "$other" "$caches" "$surf" "$size" "$@" >> "$tmp/b"
        i=$((i + 1))
    done
    line="$name,$size,$*,$caches,$runs,$(cut -d' ' -f1 "$tmp/a" | median),$(cut -d' ' -f2 "$tmp/a" | median)"
    if [ -n "$other" ]; then
        line="$line,$(cut -d' ' -f1 "$tmp/b" | median),$(cut -d' ' -f2 "$tmp/b" | median)"
    fi
    echo "$line"
}

h="case,size,options,caches,runs,wall_s,cpu_s"
[ -n "$other" ] && h="$h,other_wall_s,other_cpu_s"
echo "$h"
for caches in empty off; do
    if [ "${QUICK:-0}" = 1 ]; then
        row "T_8" "$caches" "$tmp/t8.surf" 128
    else
        row "chmutov16" "$caches" surfaces/chmutov16.surf 512
        # the default back end (a later --backend wins): on a machine
        # without a GPU the CPU ray caster, which compiles nothing
        row "chmutov16" "$caches" surfaces/chmutov16.surf 512 --backend auto
        row "T_32" "$caches" "$tmp/t32.surf" 128 --precision float
        row "T_32" "$caches" "$tmp/t32.surf" 128 --backend auto
    fi
done
