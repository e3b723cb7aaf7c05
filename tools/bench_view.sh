#!/bin/sh
# The viewer's frame times under a virtual X server (make bench): the
# steady state at full quality, the frame time while dragging (at the
# reduced resolution the viewer picks to stay near 40 ms) and the time
# from a slider move to the frame that shows it. Medians, in ms; each
# frame is rendered, drawn with its widgets and swapped.
#   sh tools/bench_view.sh BUILD_DIR
set -u
build=${1:-build}
view=$build/algsurf-view
if ! command -v xvfb-run >/dev/null 2>&1; then
    echo "bench_view: xvfb-run is missing (make deps installs xvfb)" >&2
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# run SURFACE SIZE SCRIPT_LINES...: the viewer's bench lines on stdout
# (with --backend $backend: gl unless set).
backend=gl
run() {
    surf=$1 size=$2
    shift 2
    printf '%s\n' wait-refined "$@" quit >"$tmp/script"
    xvfb-run -a -f "$tmp/xauth" -s "-screen 0 1200x1200x24" "$view" "$surf" \
        --size "${size}x$size" --backend "$backend" --script "$tmp/script" ||
        echo "bench_view: $surf at $size failed" >&2
}

# "median X ms" of a bench line
ms() { sed -n 's/.*median \([0-9.]*\) ms.*/\1/p'; }
# "drawn at WxH" of a bench line
drawn() { sed -n 's/.*drawn at \([0-9x]*\)).*/\1/p'; }

gl=$(run surfaces/sphere.surf 64 print-gl | sed -n 's/^gl: //p')
echo "algsurf-view frame times (ms, medians; Xvfb, $gl)"
echo
echo "| surface | size | backend | full quality | dragging | dragging resolution |"
echo "|---|---|---|---|---|---|"
for s in barth6 chmutov16; do
    for n in 512 1024; do
        for backend in gl cpu-fast; do
            out=$(run "surfaces/$s.surf" $n "bench-still 7" "bench-drag 4" \
                      "bench-drag 9")
            still=$(echo "$out" | grep '^bench-still' | ms)
            drag=$(echo "$out" | grep '^bench-drag' | tail -1)
            echo "| $s | ${n}² | $backend | $still | $(echo "$drag" | ms) |" \
                 "$(echo "$drag" | drawn) |"
        done
    done
done
backend=gl
echo
out=$(run surfaces/kummer.surf 512 "bench-param mu 1.0 1.3 9" \
          "bench-overlay 21")
echo "Slider move to the updated frame (Kummer quartic, mu, 512²):"
echo "$out" | sed -n 's/^bench-param mu: /  /p'
echo "Showing a drawn frame (blit, widgets, swap; 512²):"
echo "$out" | sed -n 's/^bench-overlay: /  /p'
# degree 8: each move needs a new octree, built coarse in moving frames
out=$(run surfaces/endrass8.surf 512 "bench-param a 0.9 1.1 9")
echo "Slider move to the updated frame (Endrass octic, a, 512²):"
echo "$out" | sed -n 's/^bench-param a: /  /p'

# A cold first frame (every cache off): from the viewer's start to its
# exit after one full-quality frame of Chmutov 16 at 512², with GL the
# programs compiled on the window's thread (ALGSURF_BUILD_THREADS=0)
# against the renderer's threads in contexts the viewer makes for it (one
# fewer than the cores, at least one), and the CPU ray caster (c); the
# three alternate, 3 runs each, in one X server.
workers=$(($(getconf _NPROCESSORS_ONLN) - 1))
[ "$workers" -ge 1 ] || workers=1
cat >"$tmp/cold.sh" <<EOF
for i in 1 2 3; do
    for t in 0 $workers c; do
        b=gl bt=\$t
        [ "\$t" = c ] && b=cpu-fast bt=0
        t0=\$(date +%s%N)
        ALGSURF_NO_CACHE=1 MESA_SHADER_CACHE_DISABLE=true \\
        ALGSURF_BUILD_THREADS=\$bt "$view" surfaces/chmutov16.surf \\
            --size 512x512 --backend \$b --frames 1 >/dev/null ||
            echo "failed \$t"
        echo "\$t \$(( (\$(date +%s%N) - t0) / 1000000 ))"
    done
done
EOF
xvfb-run -a -f "$tmp/xauth" -s "-screen 0 1200x1200x24" sh "$tmp/cold.sh" \
    >"$tmp/cold.out"
# "median M, best B" of the runs with THREADS
med() {
    awk -v t="$1" '$1 == t { print $2 }' "$tmp/cold.out" | sort -n |
        awk '{ v[NR] = $1 } END { print "median " v[2] ", best " v[1] }'
}
grep failed "$tmp/cold.out" >&2
echo
echo "Cold first frame (Chmutov 16, 512², caches off; 3 runs each, ms;" \
     "load average $(cut -d' ' -f1 /proc/loadavg)):"
echo "  programs built on the window's thread: $(med 0)"
echo "  on $workers build thread(s) in the viewer's shared contexts: $(med "$workers")"
echo "  the CPU ray caster's frame (--backend cpu-fast): $(med c)"
