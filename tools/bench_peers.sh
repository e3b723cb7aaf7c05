#!/bin/sh
# Equal-work benchmark against surf and jsurf: each scene of bench/scenes/
# is drawn by every program with the same equation, view and size (a .pic
# for surf, a .surf for algsurf-render, a .jsurf for jsurf where jsurf can
# frame it), and the pictures are checked to agree: the intersection over
# union of the masks (pixels that are not background) must be at least
# 0.9 against surf's picture. Times are whole processes, the median of N
# runs (wall and CPU seconds, GNU time), after one untimed run of each
# (which fills the shader caches), with and without antialiasing.
# algsurf-render twice: with its default back end (on a machine without a
# GPU the CPU ray caster up to 800,000 pixels) and with
# --backend egl (the GL renderer, llvmpipe there), "algsurf-render GL".
#
#   sh tools/bench_peers.sh [BUILD_DIR]    N=5 runs; SLOW=1 also times surf's
#                                          antialiasing = 6 on chmutov_pn_16;
#                                          SCENES="sextic decic" picks scenes
# The Kummer sweep twice: kummer_sweep, 10 frames in one process (our
# --sweep, surf's goto loop; jsurf cannot loop: 10 processes), and
# kummer_sweep_procs, 10 processes of one frame each for every program.
# Writes bench/out/peers.csv and bench/out/peers.md; exit 1 if a picture
# does not match. Peers that are not installed are reported and skipped
# (Debian packages surf-alggeo, jsurf-alggeo, default-jre-headless).
set -eu
# "wall cpu" medians in seconds of $n runs of frames "$@" (cpu = user +
# system), each run a process of this script's own (--frames).
measure() {
    set -- sh "$self" --frames "$@"
    "$@" > /dev/null 2>&1 || { echo "failed: $*" >&2; return 1; }
    : > "$tmp/t"
    i=0
    while [ "$i" -lt "$n" ]; do
        /usr/bin/time -f "%e %U %S" -o "$tmp/one" "$@" > /dev/null 2>&1 ||
            { echo "failed: $*" >&2; return 1; }
        cat "$tmp/one" >> "$tmp/t"
        i=$((i + 1))
    done
    awk '{ w[NR] = $1; c[NR] = $2 + $3 } END {
        for (i = 1; i <= NR; i++) for (j = i + 1; j <= NR; j++) {
            if (w[j] < w[i]) { t = w[i]; w[i] = w[j]; w[j] = t }
            if (c[j] < c[i]) { t = c[i]; c[i] = c[j]; c[j] = t } }
        m = int((NR + 1) / 2)
        printf "%.3f %.3f", w[m], c[m] }' "$tmp/t"
}

# A surf script for scene $1 with antialiasing $2 (set before the picture
# is drawn) that saves to $3; the Kummer sweep's value of mu is $4.
surf_script() {
    if grep -q '^antialiasing' "$scenes/$1.pic"; then set -- "$@" ""
    else set -- "$@" "antialiasing = $2;"; fi
    sed -e "s/^antialiasing *= *[0-9]*;/antialiasing = $2;/" \
        -e "s/^double mu = .*;/double mu = ${4:-1.3};/" \
        -e "s/^draw_surface;/$5 draw_surface;/" "$scenes/$1.pic"
    echo "filename = \"$3\"; color_file_format = ppm; save_color_image;"
}

# The Kummer sweep as ONE surf script (surf's language loops with "if (...)
# goto LABEL;", its only loop; a declaration inside the loop would end it,
# so the doubles are declared before the label): antialiasing $1, frame k
# saved to $2 with k in two digits (itostrn), mu = 1 + 0.54 k / 9 as in
# our --sweep mu=1:1.54:10.
surf_loop_script() {
    sed -e "s/^antialiasing *= *[0-9]*;/antialiasing = $1;/" \
        -e '/^double mu = /,$d' "$scenes/kummer_sweep.pic"
    sed -n '/^double mu = /,/^draw_surface;/p' "$scenes/kummer_sweep.pic" |
        awk -v out="$2" '
        /^double [A-Za-z0-9_]* = / { decl = decl "double " $2 ";\n"
            sub(/^double /, "") }
        /^mu = / { $0 = "mu = 1.0 + (1.54 - 1.0)*frame/9;" }
        /^draw_surface;/ { $0 = "clear_screen;\ndraw_surface;" }
        { body = body $0 "\n" }
        END { printf "%sint frame = 0;\nloop:\n%s", decl, body
            printf "filename = \"%s\" + itostrn(2, frame) + \".ppm\";\n", out
            print "color_file_format = ppm; save_color_image;"
            print "frame = frame + 1;\nif (frame < 10) goto loop;" }'
}

# The size a scene's surface file asks for (one number: square images).
size_of() { awk '$1 == "size:" { print $2 }' "$scenes/$1.surf"; }

# The 10 frames of a sweep, or the one frame of a still scene, as one
# command: "frames SCENE PROGRAM AA". kummer_sweep: algsurf-render draws
# the 10 frames in one process (--sweep) and surf in one script (a loop);
# jsurf, whose files cannot loop, runs 10 processes. kummer_sweep_procs:
# 10 processes for every program (one frame each, --param mu=...).
frames() {
    scene=$1; prog=$2; aa=$3
    mus=1.30
    case $scene in kummer_sweep*)
        mus="1.00 1.06 1.12 1.18 1.24 1.30 1.36 1.42 1.48 1.54"
        if [ "$scene" = kummer_sweep ] && [ "$prog" != jsurf ]; then
            sweep_once "$prog" "$aa"
            return
        fi
        scene=kummer_sweep ;;
    esac
    for mu in $mus; do
        case $prog in
        surf)
            surf_script "$scene" "$aa" "$tmp/surf.ppm" "$mu" > "$tmp/s.pic"
            surf-alggeo-nox -q "$tmp/s.pic" ;;
        ours|oursgl)
            opt=
            [ "$aa" = 1 ] && opt=--no-aa
            [ "$prog" = oursgl ] && opt="$opt --backend egl"
            [ "$scene" = kummer_sweep ] && opt="$opt --param mu=$mu"
            "$ours" "$scenes/$scene.surf" $opt -o "$tmp/ours.png" ;;
        jsurf)
            sed "s/^surface_parameter_a=.*/surface_parameter_a=$mu/" \
                "$scenes/$scene.jsurf" > "$tmp/j.jsurf"
            jsurf-alggeo -q "$aa" -s "$(size_of "$scene")" "$tmp/j.jsurf" \
                "$tmp/jsurf.png" ;;
        esac
    done
}

# The kummer_sweep frames of program $1 (surf or ours) in one process.
sweep_once() {
    case $1 in
    surf)
        surf_loop_script "$2" "$tmp/surf" > "$tmp/s.pic"
        surf-alggeo-nox -q "$tmp/s.pic" ;;
    ours|oursgl)
        opt=
        [ "$2" = 1 ] && opt=--no-aa
        [ "$1" = oursgl ] && opt="$opt --backend egl"
        "$ours" "$scenes/kummer_sweep.surf" $opt --sweep mu=1:1.54:10 \
            -o "$tmp/ours%02d.png" ;;
    esac
}

self=$0
scenes=bench/scenes
# One timed run: "bench_peers.sh --frames SCENE PROGRAM AA" (files in $BENCH_TMP).
if [ "${1:-}" = --frames ]; then
    tmp=$BENCH_TMP
    ours=$BENCH_OURS
    shift
    frames "$@"
    exit
fi
build=${1:-build}
n=${N:-5}
out=bench/out
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
export BENCH_TMP="$tmp" BENCH_OURS="$build/algsurf-render"
mkdir -p "$out"
ours="$build/algsurf-render"
iou="$build/mask-iou"
for p in "$ours" "$iou"; do
    [ -x "$p" ] || { echo "build $p first (make all $iou)" >&2; exit 1; }
done
have_surf=0; have_jsurf=0
command -v surf-alggeo-nox > /dev/null && have_surf=1
command -v jsurf-alggeo > /dev/null && have_jsurf=1
[ -x /usr/bin/time ] || { echo "GNU time is missing (make deps)" >&2; exit 1; }
bad=0

# Check that program $2's picture of scene $1 (no antialiasing) frames
# the same surface as surf's; print the IoU.
check() {
    r=$("$iou" "$tmp/surf.ppm" "$3" | cut -d' ' -f1)
    ok=$(awk -v r="$r" 'BEGIN { print (r >= 0.9) ? "yes" : "NO" }')
    [ "$ok" = yes ] || bad=1
    echo "$r"
}

echo "scene,program,aa,wall_s,cpu_s,iou_vs_surf" > "$out/peers.csv"
row() { printf '| %-14s | %-16s | %-11s | %7s | %7s | %6s |\n' "$@"; }
{
echo "Whole processes, median of $n runs after one untimed run; wall and"
echo "CPU (user + system) seconds; IoU: mask agreement with surf's picture."
echo "kummer_sweep: its 10 frames (mu = 1, 1.06 ... 1.54) in ONE process for"
echo "algsurf-render (--sweep mu=1:1.54:10) and ONE script for surf (a goto"
echo "loop, the only loop of its language); jsurf's files cannot loop, so its"
echo "rows are 10 processes. kummer_sweep_procs: the same 10 frames as 10"
echo "processes, one frame each, for every program. IoU: the last frame."
echo
row scene program "AA" "wall s" "CPU s" IoU
row -------------- ---------------- ----------- ------- ------- ------
} | tee "$out/peers.md"

# Time one program on one scene: "time_one SCENE PROG AA LABEL AALABEL".
time_one() {
    t=$(measure "$1" "$2" "$3") || { bad=1; return; }
    i=-
    if [ "$3" = 1 ]; then
        png=$tmp/ours.png # the last frame (mu = 1.54) of a sweep
        [ "$1" = kummer_sweep ] && png=$tmp/ours09.png
        case $2 in
        ours|oursgl) i=$(check "$1" "$2" "$png") ;;
        jsurf) i=$(check "$1" jsurf "$tmp/jsurf.png") ;;
        esac
    fi
    set -- "$1" "$4" "$5" $t "$i"
    row "$@" | tee -a "$out/peers.md"
    echo "$1,$2,$3,$4,$5,$6" >> "$out/peers.csv"
}

for scene in ${SCENES:-sextic sextic_parallel chmutov_pn_16 decic decic_parallel kummer_sweep kummer_sweep_procs}; do
    if [ "$have_surf" = 1 ]; then
        # surf first: its picture is the reference for the IoU
        time_one "$scene" surf 1 "surf" "off (1)"
        [ "$scene" = kummer_sweep ] && cp "$tmp/surf09.ppm" "$tmp/surf.ppm"
        cp "$tmp/surf.ppm" "$tmp/ref.ppm"
    fi
    cp "$tmp/ref.ppm" "$tmp/surf.ppm" 2> /dev/null || true
    time_one "$scene" ours 1 "algsurf-render" "off"
    time_one "$scene" oursgl 1 "algsurf-render GL" "off"
    if [ "$have_jsurf" = 1 ] && [ -f "$scenes/${scene%_procs}.jsurf" ]; then
        cp "$tmp/ref.ppm" "$tmp/surf.ppm" 2> /dev/null || true
        time_one "$scene" jsurf 1 "jsurf" "-q 1"
    fi
    surf_aa=4
    [ "$scene" = chmutov_pn_16 ] && surf_aa=6
    if [ "$have_surf" = 1 ] && { [ "$surf_aa" != 6 ] || [ "${SLOW:-0}" = 1 ]; }; then
        time_one "$scene" surf "$surf_aa" "surf" "on ($surf_aa)"
    fi
    time_one "$scene" ours 0 "algsurf-render" "silhouettes"
    time_one "$scene" oursgl 0 "algsurf-render GL" "silhouettes"
    if [ "$have_jsurf" = 1 ] && [ -f "$scenes/${scene%_procs}.jsurf" ]; then
        time_one "$scene" jsurf 2 "jsurf" "-q 2"
    fi
done
[ "$have_surf" = 1 ] || echo "surf (surf-alggeo) is not installed: no reference pictures"
[ "$have_jsurf" = 1 ] || echo "jsurf (jsurf-alggeo) is not installed"
if [ "$bad" != 0 ]; then
    echo "a picture did not match surf's (IoU < 0.9) or a program failed" >&2
    exit 1
fi
