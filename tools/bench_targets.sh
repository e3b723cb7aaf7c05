#!/bin/sh
# The speed targets against what this run of make bench measured, as CSV
# on stdout (tools/bench.sh keeps it as bench/out/targets.csv and .md):
# each target, its goal, the measured value, "over" (how many times the
# goal it took: above 1 is missed by that factor), met, and where missed
# what limits it (docs/DESIGN.md has the measurements behind each).
# Reads DIR/pixels.csv (GL frames, default precision), caster_frames.csv
# (the CPU ray caster's frames), startup.csv, cold.csv and, where they
# are there, frames.md (algsurf-bench's table: GL frames in float) and
# peers.csv (make bench-peers).
#   sh tools/bench_targets.sh [DIR]
set -eu
dir=${1:-bench/out}
for f in pixels.csv caster_frames.csv startup.csv cold.csv; do
    [ -r "$dir/$f" ] || { echo "bench_targets: $dir/$f is missing (make bench writes it)" >&2; exit 1; }
done

echo "target,goal,measured,over,met,limit"

# row TARGET GOAL MEASURED UNIT LIMIT: lower is better
row() {
    awk -v t="$1" -v g="$2" -v m="$3" -v u="$4" -v l="$5" 'BEGIN {
        if (m == "") { printf "%s,%s %s,not measured,-,-,-\n", t, g, u; exit }
        o = m / g
        met = o <= 1 ? "yes" : "no"
        printf "%s,%s %s,%s %s,%.2f,%s,%s\n", t, g, u, m, u, o, met,
            met == "yes" ? "-" : l }'
}

# frame_ms of CASE at SIZE in a bench-sweep CSV
frame_ms() {
    awk -F, -v c="$2" -v s="$3" '$1 == c && $3 == s { print $10 }' "$dir/$1"
}

# frame ms of SURFACE at 512² with AA in float from algsurf-bench's table
# (frames.md, where this run has it)
float_ms() {
    [ -r "$dir/frames.md" ] || return 0
    awk -F'|' -v c="$1" '$2 ~ c && $3 + 0 == 512 && $4 ~ /on/ && $5 ~ /float/ &&
        $6 ~ /bezier/ { print $13 + 0; exit }' "$dir/frames.md"
}

row "Barth sextic 512² with AA: a frame (GL at the default precision)" 25 \
    "$(frame_ms pixels.csv surfaces/barth6.surf 512)" ms \
    "llvmpipe on the machine's cores: every drawn pixel runs the root search and the uncertain test; a silhouette sample costs about 1.8x a fragment"
row "Barth sextic 512² with AA: a frame (GL in float)" 25 \
    "$(float_ms barth6.surf)" ms \
    "llvmpipe as above without the double re-trace"
row "Barth sextic 512² with AA: a frame (CPU ray caster)" 25 \
    "$(frame_ms caster_frames.csv "surfaces/barth6.surf (caster)" 512)" ms \
    "the root search's dependent chains in double: four rays in vector lanes (0.73 of one ray's instructions; 0.78 of the CPU time with the lanes' shading) still wait on a division per Horner pass and on the slowest lane's Newton steps; the machine's speed on the day (GL's frame in float is the yardstick)"
row "Chmutov 16 512² with AA: a frame (GL at the default precision)" 250 \
    "$(frame_ms pixels.csv surfaces/chmutov16.surf 512)" ms \
    "the double re-trace of the uncertain pixels and the contraction of every slab a ray crosses"
row "Chmutov 16 512² with AA: a frame (GL in float)" 250 \
    "$(float_ms chmutov16.surf)" ms \
    "the contraction of every slab a ray crosses (170 texel fetches a pixel)"
row "Chmutov 16 512² with AA: a frame (CPU ray caster)" 250 \
    "$(frame_ms caster_frames.csv "surfaces/chmutov16.surf (caster)" 512)" ms \
    "the root search in every slab a ray crosses before its hit (its set-up is 13 ms of a frame); the machine's speed on the day: 245 ms on a quieter one"

startup() {
    awk -F, -v b="$1" '$1 == b { printf "%.1f", 1000 * $4 }' "$dir/startup.csv"
}
row "sphere 64² whole process with warm caches (EGL)" 30 "$(startup egl)" ms \
    "loading Mesa's driver with LLVM and making the EGL context (about 30 ms of CPU) before the first draw"
row "sphere 64² whole process with warm caches (default back end)" 30 \
    "$(startup auto)" ms "-"

cold() {
    awk -F, -v c="$1" -v o="$2" '$1 == c && $3 == o && $4 == "empty" { print $6 }' "$dir/cold.csv"
}
row "cold first frame of Chmutov 16 512² (EGL)" 1.5 "$(cold chmutov16 "")" s \
    "LLVM's code generation for the unrolled ray-casting and antialiasing shaders on llvmpipe"
row "cold first frame of Chmutov 16 512² (default back end)" 1.5 \
    "$(cold chmutov16 "--backend auto")" s "-"
row "cold first frame of T_32 128² in float (EGL)" 5 \
    "$(cold T_32 "--precision float")" s \
    "LLVM's code generation (rolled kernels) and a degree-32 frame's own CPU plan"
row "cold first frame of T_32 128² (default back end)" 5 \
    "$(cold T_32 "--backend auto")" s "-"

[ -r "$dir/peers.csv" ] || exit 0
# make bench-peers: ours (the default back end) against surf and jsurf
peer() { # SCENE PROGRAM AA: wall_s
    awk -F, -v s="$1" -v p="$2" -v a="$3" '$1 == s && $2 == p && index($3, a) == 1 { print $4 }' "$dir/peers.csv"
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (a != "" && b != "" && b > 0) printf "%.2f", a / b }'; }
row "sextic without AA: algsurf / surf wall (bench-peers)" 1.0 \
    "$(ratio "$(peer sextic algsurf-render off)" "$(peer sextic surf off)")" x \
    "process start; the frame plan and PNG output are a third of a 70 ms process"
row "sextic with AA: algsurf / surf wall (bench-peers)" 1.0 \
    "$(ratio "$(peer sextic algsurf-render silhouettes)" "$(peer sextic surf on)")" x "-"
# 20x faster with AA: ours / surf at most 0.05, against surf's AA run
# (SLOW=1 make bench-peers; about 2 minutes a run)
ours16=$(peer chmutov_pn_16 algsurf-render silhouettes)
surf16=$(peer chmutov_pn_16 surf on)
if [ -n "$surf16" ]; then
    row "chmutov_pn_16 with AA: algsurf / surf wall at most 1/20 (bench-peers)" 0.05 \
        "$(ratio "$ours16" "$surf16")" x \
        "the degree-16 frame (above)"
else
    echo "chmutov_pn_16 with AA: algsurf / surf wall at most 1/20 (bench-peers),0.05 x,not measured,-,-,surf's antialiasing was not timed (SLOW=1 make bench-peers times it); against surf without AA: $(ratio "$ours16" "$(peer chmutov_pn_16 surf off)") x"
fi
for s in $(awk -F, '$2 == "jsurf" { print $1 }' "$dir/peers.csv" | sort -u); do
    for aa in "off:-q 1" "silhouettes:-q 2"; do
        row "$s AA ${aa%%:*}: algsurf / jsurf wall (bench-peers)" 1.0 \
            "$(ratio "$(peer "$s" algsurf-render "${aa%%:*}")" "$(peer "$s" jsurf "${aa#*:}")")" x "-"
    done
done
