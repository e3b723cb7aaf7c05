#!/bin/sh
# The gallery, surfaces/*.surf: each file carries what the gallery promises
# (title, description, degree, singular points and source), renders at a
# small size without error through the GL path (EGL) and the CPU ray
# caster with its own camera and clip region, shows the surface (a share
# of the pixels hit), and has the hit mask of the double-precision CPU
# reference renderer in both.
#   sh tests/cli_gallery.sh BUILD_DIR
set -u
build=${1:-build}
render=$build/algsurf-render
top=$(cd "$(dirname "$0")/.." && pwd)
side=64
min_files=40
min_hits=$((side * side / 20))     # 5% of the pixels show the surface
max_off=$((side * side / 100))     # at most 1% differ from the reference
if [ ! -x "$render" ]; then
    echo "cli_gallery: $render is not built"
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=0 n=0

bad() {
    echo "cli_gallery: FAIL: $*"
    failed=1
}

# The depth values of a PFM written for a side x side image, one a line.
pfm_values() {
    tail -c $((side * side * 4)) "$1" | od -An -v -tf4 -w4
}

# "HITS OFF": pixels the image hits, and pixels where it and the
# reference disagree about a hit.
mask_stats() {
    pfm_values "$1" >"$tmp/a" && pfm_values "$2" >"$tmp/b" &&
        paste "$tmp/a" "$tmp/b" | awk '
            { h += ($1 >= 0); d += (($1 >= 0) != ($2 >= 0)) }
            END { printf "%d %d\n", h, d }'
}

for f in "$top"/surfaces/*.surf; do
    name=$(basename "$f" .surf)
    n=$((n + 1))
    for key in title description; do
        grep -q "^$key: ." "$f" || bad "$name: no '$key:' line"
    done
    for word in "Singular points" "Source"; do
        grep -q "^# $word: ." "$f" || bad "$name: no '# $word:' comment"
    done
    grep -q "^# .*degree [0-9]" "$f" || grep -q "^# Degree [0-9]" "$f" ||
        bad "$name: the degree is not stated in a comment"
    if ! "$render" "$f" -o "$tmp/$name.cpu.png" --depth "$tmp/$name.cpu.pfm" \
            --size "${side}x$side" --no-aa -b cpu 2>"$tmp/err"; then
        bad "$name: reference render failed: $(head -n 1 "$tmp/err")"
        continue
    fi
    for b in egl cpu-fast; do
        if ! "$render" "$f" -o "$tmp/$name.png" --depth "$tmp/$name.pfm" \
                --size "${side}x$side" --no-aa -b $b 2>"$tmp/err"; then
            bad "$name: render with $b failed: $(head -n 1 "$tmp/err")"
            continue
        fi
        [ -s "$tmp/err" ] && bad "$name ($b): messages: $(head -n 1 "$tmp/err")"
        set -- $(mask_stats "$tmp/$name.pfm" "$tmp/$name.cpu.pfm")
        [ "${1:-0}" -ge "$min_hits" ] ||
            bad "$name ($b): only ${1:-0} of $((side * side)) pixels hit the surface"
        [ "${2:-0}" -le "$max_off" ] ||
            bad "$name ($b): ${2:-0} pixels differ from the reference (limit $max_off)"
    done
done
# The degree each file states is the degree of its equation: checked by
# test_parse (test_gallery_degrees).
[ "$n" -ge "$min_files" ] || bad "only $n surfaces (at least $min_files)"
[ "$failed" = 0 ] && echo "cli_gallery: $n surfaces rendered and checked"
exit $failed
