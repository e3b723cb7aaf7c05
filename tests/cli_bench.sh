#!/bin/sh
# make bench's own tools: bench-sweep --cpu times the CPU ray caster (no
# GL) and checks its depth against the reference renderer; bench_targets.sh
# reads the run's CSVs and says, per target, how far off it is and what
# limits it where missed, and refuses to run without them.
#   sh tests/cli_bench.sh BUILD_DIR
set -u
build=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=0
bad() {
    echo "cli_bench: FAIL: $*"
    failed=1
}

# A caster row: the header's 16 fields, degree 2, 64 px, 2 frames, a
# positive frame time, no GPU memory, double, and agreement with the
# reference (a sphere: no pixel may differ).
"$build/bench-sweep" --header > "$tmp/h.csv"
if ! "$build/bench-sweep" --cpu file surfaces/sphere.surf 64 2 > "$tmp/row.csv" 2> "$tmp/err"; then
    bad "bench-sweep --cpu failed: $(cat "$tmp/err")"
else
    awk -F, -v hn="$(awk -F, '{ print NF }' "$tmp/h.csv")" '
        NF != hn { print "fields: " NF " against the header'"'"'s " hn; exit }
        $1 != "surfaces/sphere.surf (caster)" { print "case: " $1; exit }
        $2 != 2 || $3 != 64 || $4 != 2 { print "degree, size, frames: " $2 " " $3 " " $4; exit }
        !($10 > 0) { print "frame_ms: " $10; exit }
        $13 != 0 || $14 != "double" { print "gpu_bytes, precision: " $13 " " $14; exit }
        $15 != 0 || $16 != 0 { print "against the reference: " $15 " " $16; exit }' \
        "$tmp/row.csv" > "$tmp/why"
    [ -s "$tmp/why" ] && bad "bench-sweep --cpu row: $(cat "$tmp/why"): $(cat "$tmp/row.csv")"
fi
"$build/bench-sweep" --cpu file surfaces/sphere.surf 0 > /dev/null 2> "$tmp/err" &&
    bad "bench-sweep --cpu accepted size 0"

# bench_targets.sh on a run's CSVs: the sextic frame at 50 ms is missed
# 2x (with the limit named), the caster's 20 ms met; a target without its
# row says "not measured"; without peers.csv no peer rows.
mkdir "$tmp/out"
h=$(cat "$tmp/h.csv")
{ echo "$h"
  echo "surfaces/barth6.surf,6,512,3,90,10,2,0.3,40,50.00,70,1,1,float,0,0"
  echo "surfaces/chmutov16.surf,16,512,3,900,20,30,1,200,240.00,400,1,1,float,0,0"; } > "$tmp/out/pixels.csv"
{ echo "$h"
  echo "surfaces/barth6.surf (caster),6,512,3,90,0,2,0,18,20.00,38,1,0,double,0,0"; } > "$tmp/out/caster_frames.csv"
printf 'backend,size,runs,wall_s,cpu_s\nauto,64,11,0.0150,0.010\negl,64,11,0.0800,0.060\n' > "$tmp/out/startup.csv"
printf 'case,size,options,caches,runs,wall_s,cpu_s\nchmutov16,512,,empty,3,3.00,4.00\n' > "$tmp/out/cold.csv"
if ! sh tools/bench_targets.sh "$tmp/out" > "$tmp/t.csv" 2> "$tmp/err"; then
    bad "bench_targets.sh failed: $(cat "$tmp/err")"
fi
line() { grep -F "$1" "$tmp/t.csv"; }
case $(line "Barth sextic 512² with AA: a frame (GL at the default precision)") in
    *",25 ms,50.00 ms,2.00,no,llvmpipe"*) ;;
    *) bad "missed sextic target: $(line "Barth sextic 512² with AA: a frame (GL at the default precision)")" ;;
esac
case $(line "Barth sextic 512² with AA: a frame (CPU ray caster)") in
    *",25 ms,20.00 ms,0.80,yes,-") ;;
    *) bad "met caster target: $(line "a frame (CPU ray caster)" | head -n 1)" ;;
esac
case $(line "Chmutov 16 512² with AA: a frame (CPU ray caster)") in
    *",not measured,"*) ;;
    *) bad "a target without its row: $(line "Chmutov 16 512² with AA: a frame (CPU ray caster)")" ;;
esac
case $(line "cold first frame of Chmutov 16 512² (EGL)") in
    *",1.5 s,3.00 s,2.00,no,"*) ;;
    *) bad "cold target: $(line "cold first frame of Chmutov 16 512² (EGL)")" ;;
esac
line "bench-peers" > /dev/null && bad "peer rows without peers.csv"
rm "$tmp/out/cold.csv"
sh tools/bench_targets.sh "$tmp/out" > /dev/null 2> "$tmp/err" &&
    bad "bench_targets.sh ran without cold.csv"
grep -q "cold.csv is missing" "$tmp/err" || bad "no message for a missing CSV: $(cat "$tmp/err")"

[ "$failed" = 0 ] && echo "cli_bench: bench-sweep --cpu and the targets table"
exit "$failed"
