#!/bin/sh
# algsurf-render --sweep: every frame of a sweep, drawn in one process by
# one renderer, is byte for byte the PNG that a separate run with --param
# NAME=VALUE writes, VALUE being the frame's value as --stats prints it
# (and, where the steps are exact binary fractions, the value computed
# here). On the GPU (when a GL back end works here) and on the CPU.
#   sh tests/cli_sweep.sh BUILD_DIR
set -u
build=${1:-build}
render=$build/algsurf-render
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=0
bad() { echo "cli_sweep: FAIL $*"; failed=1; }

# The options for words NAME=VALUE: --turn VALUE for turn=VALUE, else
# OPT NAME=VALUE ("as_options OPT WORD...").
as_options() {
    opt=$1
    shift
    for w in "$@"; do
        case $w in
        turn=*) printf ' --turn %s' "${w#turn=}" ;;
        *) printf ' %s %s' "$opt" "$w" ;;
        esac
    done
}

# sweep LABEL WANT "SPECS" ARGS...: a sweep (--sweep of each of SPECS,
# --turn of one turn=FROM:TO:N)
# with --stats into $tmp/LABEL/f%d.png, then each frame again as its own
# run of ARGS with the values --stats printed; WANT is the list of the
# first parameter's values it must print, or -.
sweep() {
    label=$1 want=$2 specs=$3
    shift 3
    mkdir -p "$tmp/$label"
    # shellcheck disable=SC2086
    sw=$(as_options --sweep $specs)
    # shellcheck disable=SC2086
    if ! "$render" "$@" $sw --stats -o "$tmp/$label/f%d.png" \
            2> "$tmp/$label/err"; then
        bad "$label: the sweep failed: $(head -n 3 "$tmp/$label/err")"
        return
    fi
    grep '^frame [0-9]*:' "$tmp/$label/err" > "$tmp/$label/frames"
    got=$(sed 's/^frame [0-9]*: \([^ ,]*\).*/\1/; s/^[^=]*=//' \
        "$tmp/$label/frames" | tr '\n' ' ')
    [ "$want" = - ] || [ "$got" = "$want " ] ||
        bad "$label: values '$got', not '$want '"
    grep -q '^sweep: [0-9]* frames in' "$tmp/$label/err" ||
        bad "$label: no summary line"
    n=0
    while read -r _ k rest; do
        k=${k%:}
        params=$(echo "$rest" | sed 's/,.*//')
        # shellcheck disable=SC2086
        opts=$(as_options --param $params)
        # shellcheck disable=SC2086
        "$render" "$@" $opts -o "$tmp/$label/one$k.png" 2> /dev/null ||
            { bad "$label: frame $k alone failed"; continue; }
        cmp -s "$tmp/$label/f$k.png" "$tmp/$label/one$k.png" ||
            bad "$label: frame $k ($params) differs from its own run"
        n=$((n + 1))
    done < "$tmp/$label/frames"
    [ "$n" -ge 2 ] || bad "$label: $n frames compared"
    [ -f "$tmp/$label/f$n.png" ] && bad "$label: a frame too many"
}

kummer=surfaces/kummer.surf
sweep cpu "1 1.25 1.5" mu=1:1.5:3 "$kummer" -b cpu --size 48x40
# steps that are no binary fractions: the printed values must reproduce
sweep cpu-inexact - mu=1.7:1.1:4 "$kummer" -b cpu --size 40x40
sweep cpu-two "1 1.25 1.5" "r=1:1.5:3 a=1:0:3" \
    -e 'x^2 + y^2 + z^2 - r^2 + a*x*y*z' -b cpu --size 40x40
# a turn (with a parameter), and its frame at 0 degrees is the plain picture
sweep cpu-turn "1 1.25 1.5" "mu=1:1.5:3 turn=0:90:3" "$kummer" -b cpu \
    --size 40x40
"$render" "$kummer" -b cpu --size 40x40 --param mu=1 -o "$tmp/plain.png" &&
    cmp -s "$tmp/plain.png" "$tmp/cpu-turn/f0.png" ||
    bad "cpu-turn: the frame turned by 0 degrees is not the plain picture"
"$render" "$kummer" -b cpu --size 40x40 --param mu=1.25 -o "$tmp/plain1.png" &&
    ! cmp -s "$tmp/plain1.png" "$tmp/cpu-turn/f1.png" ||
    bad "cpu-turn: the frame turned by 45 degrees is not turned"
# the CPU ray caster (no GL needed), and the default back end, whichever
# it picks here
sweep fast "1 1.25 1.5" mu=1:1.5:3 "$kummer" -b cpu-fast --size 96x80
sweep fast-turn - turn=-30:330:4 "$kummer" -b cpu-fast --size 64x64
sweep auto - mu=1.1:1.6:3 "$kummer" --size 64x64
if "$render" -e 'x^2 + y^2 + z^2 - 1' -b egl --size 8x8 -o "$tmp/gl.png" \
        2> /dev/null; then
    sweep gl "1 1.25 1.5" mu=1:1.5:3 "$kummer" -b egl --size 96x80
    sweep gl-noaa - mu=1.1:1.6:5 "$kummer" -b egl --size 64x64 --no-aa
    sweep gl-turn - turn=-30:330:4 "$kummer" -b egl --size 64x64
    # the later frames use the first frame's programs
    sed -n 's/.*compile [0-9.]* ms (\([0-9]*\) programs from the cache, \([0-9]*\) built).*/\1 \2/p' \
        "$tmp/gl-noaa/err" | tail -n +2 | grep -v '^0 0$' > "$tmp/progs"
    [ -s "$tmp/progs" ] && bad "gl-noaa: a later frame loaded or built programs"
    # --draft: the frames whose parameter moved get coarse octrees (fewer
    # cells; the first frame's is the full one) and pictures within the
    # golden tolerance of the full frames'
    mkdir -p "$tmp/draft" "$tmp/full"
    for m in draft full; do
        "$render" surfaces/endrass8.surf -b egl --size 96x80 --sweep a=0.9:1.1:3 \
            -o "$tmp/$m/f%d.png" --stats $([ $m = draft ] && echo --draft) \
            2>"$tmp/$m/err" || bad "draft: the $m sweep failed"
        sed -n 's/.*octree \([0-9]*\) cells.*/\1/p' "$tmp/$m/err" \
            >"$tmp/$m/cells"
    done
    for k in 0 1 2; do
        "$build/tests/imgcmp" golden "$tmp/draft/f$k.png" "$tmp/full/f$k.png" \
            "$tmp/draft/diff$k.png" >/dev/null ||
            bad "draft: frame $k is not the full frame's picture"
        d=$(sed -n "$((k + 1))p" "$tmp/draft/cells")
        f=$(sed -n "$((k + 1))p" "$tmp/full/cells")
        if [ "$k" = 0 ]; then
            [ "$d" = "$f" ] || bad "draft: frame 0 has $d cells, not $f"
        elif [ -z "$d" ] || [ -z "$f" ] || [ $((4 * d)) -ge "$f" ]; then
            bad "draft: frame $k has ${d:-no} cells against ${f:-no}"
        fi
    done
else
    echo "cli_sweep: no GL back end here: the GPU sweeps were not run (skipped)"
fi
# frame names: %03d, and %% for a percent sign
"$render" "$kummer" -b cpu --size 16x16 --sweep mu=1:1.2:2 \
    -o "$tmp/p%%_%03d.png" 2> /dev/null &&
    [ -f "$tmp/p%_000.png" ] && [ -f "$tmp/p%_001.png" ] ||
    bad "the pattern p%%_%03d.png did not give p%_000.png and p%_001.png"
[ $failed = 0 ] && echo "cli_sweep: every frame equals its own run"
exit $failed
