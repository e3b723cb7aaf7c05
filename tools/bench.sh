#!/bin/sh
# make bench: the frame-time table (algsurf-bench), a sweep over degree
# and one over pixel count (bench-sweep, one process per row), the CPU ray
# caster's frames (bench-sweep --cpu), start-up (tools/bench_startup.sh),
# cold first frames (tools/bench_cold.sh), the CPU ray caster against GL
# (tools/bench_caster.sh) and the targets against them all
# (tools/bench_targets.sh), written to bench/out/ as CSV and Markdown, and
# plotted with gnuplot.
#
#   sh tools/bench.sh [BUILD_DIR]        QUICK=1: fewer rows (a smoke run)
set -eu
build=${1:-build}
out=bench/out
mkdir -p "$out"
sweep="$build/bench-sweep"
for p in "$sweep" "$build/algsurf-bench"; do
    [ -x "$p" ] || { echo "build $p first" >&2; exit 1; }
done
if [ "${QUICK:-0}" = 1 ]; then
    degrees="2 4 8"; sizes="64 128"; frames=1
else
    degrees="2 3 4 6 8 10 12 16 20 24 28 32"; sizes="128 256 512 1024"
    frames=3
fi

# Markdown from CSV: "md FILE.csv > FILE.md"
md() {
    awk -F, 'NR == 1 { s = "|"; t = "|"
                      for (i = 1; i <= NF; i++) { s = s " " $i " |"; t = t "---|" }
                      print s; print t; next }
             { s = "|"; for (i = 1; i <= NF; i++) s = s " " $i " |"; print s }' "$1"
}

echo "== frame times (algsurf-bench)"
"$build/algsurf-bench" ${QUICK:+--quick} | tee "$out/frames.md"

echo "== ms per frame against degree: T_d(x)+T_d(y)+T_d(z)+1, 256x256"
"$sweep" --header > "$out/degree.csv"
for d in $degrees; do
    "$sweep" degree "$d" 256 "$frames" | tee -a "$out/degree.csv"
done
md "$out/degree.csv" > "$out/degree.md"

echo "== ms per frame against pixel count: Barth sextic and Chmutov 16"
"$sweep" --header > "$out/pixels.csv"
for f in surfaces/barth6.surf surfaces/chmutov16.surf; do
    for s in $sizes; do
        "$sweep" file "$f" "$s" "$frames" | tee -a "$out/pixels.csv"
    done
done
md "$out/pixels.csv" > "$out/pixels.md"

echo "== ms per frame of the CPU ray caster: Barth sextic and Chmutov 16, 512x512"
"$sweep" --header > "$out/caster_frames.csv"
for f in surfaces/barth6.surf surfaces/chmutov16.surf; do
    "$sweep" --cpu file "$f" 512 "$frames" | tee -a "$out/caster_frames.csv"
done
md "$out/caster_frames.csv" > "$out/caster_frames.md"

echo "== start-up, whole process: a 64x64 sphere with warm caches"
if [ "${QUICK:-0}" = 1 ]; then
    sh tools/bench_startup.sh "$build" 3 > "$out/startup.csv"
else
    sh tools/bench_startup.sh "$build" 11 > "$out/startup.csv"
fi
md "$out/startup.csv" | tee "$out/startup.md"

echo "== cold first frames, whole process: caches empty, and off"
sh tools/bench_cold.sh "$build" > "$out/cold.csv"
md "$out/cold.csv" | tee "$out/cold.md"

echo "== whole processes: the CPU ray caster against GL, one frame with antialiasing"
if [ "${QUICK:-0}" = 1 ]; then
    sh tools/bench_caster.sh "$build" 128 1 > "$out/caster.csv"
else
    sh tools/bench_caster.sh "$build" 512 5 > "$out/caster.csv"
fi
md "$out/caster.csv" | tee "$out/caster.md"

echo "== the targets (bench/out/peers.csv from make bench-peers where it is there)"
sh tools/bench_targets.sh "$out" > "$out/targets.csv"
md "$out/targets.csv" | tee "$out/targets.md"

if command -v gnuplot > /dev/null; then
    gnuplot -e "out='$out'" tools/bench_plots.gp
    echo "plots: $out/degree.svg $out/pixels.svg $out/accuracy.svg"
else
    echo "gnuplot is missing (make deps installs gnuplot-nox): no plots"
fi
