#!/bin/sh
# A machine without a GL back end (Mesa told to load a driver it does not
# have): the GL test programs skip every test, say why, and exit 77, which
# tests/run.sh reports as "skipped: no GL back end", never as passed; the
# tests that need no GL still run and pass.
#   sh tests/cli_nogl.sh BUILD_DIR
set -u
build=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=0
bad() {
    echo "cli_nogl: FAIL: $*"
    failed=1
}
nogl() {
    GALLIUM_DRIVER=no-such-driver EGL_LOG_LEVEL=fatal "$@"
}
for t in test_gl test_soak test_accuracy test_cache test_kernels \
    test_shader_roots; do
    nogl "$build/tests/$t" >"$tmp/out" 2>&1
    rc=$?
    [ $rc = 77 ] || bad "$t without GL: exit $rc, not 77 (skipped)"
    grep -q '^skipped: no GL back end: no GL back end could be started' \
        "$tmp/out" || bad "$t without GL does not say why it skips"
    ran=$(sed -n 's/^\[==========\] Running \([0-9]*\) test(s)\.$/\1/p' "$tmp/out")
    skip=$(sed -n 's/^ \([0-9]*\) SKIPPED TEST(S)$/\1/p' "$tmp/out")
    [ -n "$ran" ] && [ "$ran" = "$skip" ] ||
        bad "$t without GL: $skip of $ran tests skipped"
    grep -q 'PASSED  \] [1-9]' "$tmp/out" && bad "$t without GL passed a test"
done
# The CPU-only programs do not need GL.
for t in test_plan test_scene test_reference test_caster; do
    nogl "$build/tests/$t" >"$tmp/out" 2>&1 ||
        bad "$t failed without GL: $(tail -n 3 "$tmp/out")"
done
# algsurf-render's CPU back ends draw without GL: the CPU ray caster's
# picture (without antialiasing) is the reference renderer's, within
# imgcmp's tolerance of 8 levels, on all but 0.1% of the pixels.
for b in cpu cpu-fast; do
    nogl "$build/algsurf-render" surfaces/barth6.surf -s 160x120 --no-aa \
        --backend $b -o "$tmp/$b.png" >"$tmp/out" 2>&1 ||
        bad "--backend $b without GL: $(tail -n 2 "$tmp/out")"
done
if [ -f "$tmp/cpu.png" ] && [ -f "$tmp/cpu-fast.png" ]; then
    n=$("$build/tests/imgcmp" diff "$tmp/cpu.png" "$tmp/cpu-fast.png")
    [ "${n:-99999}" -le 19 ] ||
        bad "--backend cpu-fast differs from --backend cpu on ${n:-?} pixels"
fi
# its silhouettes against the reference renderer at twice the size
# without antialiasing (imgcmp supersampled): T_28, where GL's samples
# were worse than none (mean error per channel 12.6 at 128^2)
"$build/bench-sweep" surface 28 >"$tmp/t28.surf"
nogl "$build/algsurf-render" "$tmp/t28.surf" -s 64x64 --backend cpu-fast \
    -o "$tmp/aa28.png" >"$tmp/out" 2>&1 &&
    nogl "$build/algsurf-render" "$tmp/t28.surf" -s 128x128 --backend cpu \
        --no-aa -o "$tmp/ref28.png" >"$tmp/out" 2>&1 ||
    bad "T_28 without GL failed: $(tail -n 2 "$tmp/out")"
m=$("$build/tests/imgcmp" supersampled "$tmp/ref28.png" "$tmp/aa28.png" |
    sed -n 's/^mean error per channel \([0-9.]*\),.*/\1/p')
awk -v m="${m:-99}" 'BEGIN { exit !(m < 1) }' ||
    bad "T_28's silhouettes are ${m:-?} levels a channel off the supersampled reference (at most 1)"
nogl "$build/algsurf-render" surfaces/barth6.surf -s 64x64 --backend cpu-fast \
    --singularities mark -o "$tmp/sing.png" >"$tmp/out" 2>&1 ||
    bad "--backend cpu-fast --singularities mark failed: $(tail -n 2 "$tmp/out")"
# Without --backend, on a machine that shows no GPU, a small scene of low
# degree is drawn by the CPU ray caster: GL need not work at all.
if ! ls /dev/dri/renderD* /dev/nvidia0 >/dev/null 2>&1; then
    nogl "$build/algsurf-render" surfaces/kummer.surf -s 64x48 --stats \
        -o "$tmp/auto.png" >"$tmp/out" 2>&1 ||
        bad "the default back end without GL failed: $(tail -n 2 "$tmp/out")"
    grep -q '^backend cpu-fast' "$tmp/out" ||
        bad "the default back end without a GPU is not cpu-fast: $(head -n 1 "$tmp/out")"
    # at every degree the caster too: above 24 GL's silhouette samples get
    # no uncertain test (T_28's antialiased picture through GL was further
    # from the supersampled reference than no antialiasing at all)
    nogl "$build/algsurf-render" surfaces/chmutov24.surf -s 64x48 --stats \
        -o "$tmp/auto24.png" >"$tmp/out" 2>&1 ||
        bad "degree 24 without GL failed: $(tail -n 2 "$tmp/out")"
    grep -q '^backend cpu-fast' "$tmp/out" ||
        bad "degree 24 without a GPU is not drawn by cpu-fast: $(head -n 1 "$tmp/out")"
    nogl "$build/algsurf-render" "$tmp/t28.surf" -s 32x24 --stats \
        -o "$tmp/auto28.png" >"$tmp/out" 2>&1 ||
        bad "degree 28 without GL failed: $(tail -n 2 "$tmp/out")"
    grep -q '^backend cpu-fast' "$tmp/out" ||
        bad "degree 28 without a GPU is not drawn by cpu-fast: $(head -n 1 "$tmp/out")"
    # past the caster's pixel count, GL
    nogl "$build/algsurf-render" surfaces/sphere.surf -s 1000x1000 \
        -o "$tmp/big.png" >"$tmp/out" 2>&1 &&
        bad "a 1000x1000 frame without GL did not ask for GL (the caster's limit is 800,000 pixels)"
else
    echo "cli_nogl: this machine shows a GPU: the default back end's choice without one was not checked"
fi
[ $failed = 0 ] && echo "cli_nogl: without GL the GL tests skip (exit 77) and the rest pass"
exit $failed
