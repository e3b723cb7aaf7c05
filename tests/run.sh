#!/bin/sh
# Run every test program and the command-line tests; print a summary.
#   tests/run.sh BUILD_DIR
set -u
build=${1:-build}
failed=""
skipped=""
n=0

# Sanitizer build: leak checking on, with the GL stack's own leaks
# suppressed (tests/lsan/); the shim keeps driver modules mapped so their
# frames can be matched by name.
if [ "${SANITIZE:-0}" = 1 ]; then
    cc -shared -fPIC -O1 -o "$build/nodlclose.so" tests/lsan/nodlclose.c || exit 1
    export LD_PRELOAD="$PWD/$build/nodlclose.so"
    export ASAN_OPTIONS="detect_leaks=1:verify_asan_link_order=0:abort_on_error=0"
    export LSAN_OPTIONS="suppressions=$PWD/tests/lsan/suppressions.txt:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
fi
# Shader programs are cached in a directory of this run's own (removed at
# the end), never in the user's cache.
ALGSURF_CACHE_DIR=$(mktemp -d) || exit 1
export ALGSURF_CACHE_DIR
runtmp=$(mktemp -d) || exit 1
trap 'rm -rf "$ALGSURF_CACHE_DIR" "$runtmp"' EXIT
# run_once_more NAME CMD...: run CMD, its output shown as it comes; its
# exit status. LeakSanitizer's stop-the-world tracer can itself crash at a
# process's exit ("Tracer caught signal 11", then "LeakSanitizer has
# encountered a fatal error"): a fault of the sanitizer runtime, known to
# strike at random, not a leak report (a leak prints "detected memory
# leaks"). Seen in two of three sanitizer runs of cli_view.sh, each time
# in another of the viewer's sessions, every thread of ours joined. A run
# that failed with that message and no leak report runs again, saying
# so, at most twice; any other failure, or a third such one, stands.
run_once_more() {
    rname=$1
    shift
    rlog=$runtmp/run.log
    rtry=1
    while :; do
        { "$@" 2>&1; echo $? >"$rlog.rc"; } | tee "$rlog"
        rrc=$(cat "$rlog.rc")
        if [ "$rtry" -ge 3 ] || [ "$rrc" = 0 ] || [ "$rrc" = 77 ] ||
            ! grep -q "LeakSanitizer has encountered a fatal error" \
                "$rlog" ||
            grep -q "LeakSanitizer: detected memory leaks" "$rlog"; then
            break
        fi
        rtry=$((rtry + 1))
        echo "$rname: LeakSanitizer's tracer crashed at a process's exit" \
            "(the sanitizer runtime's fault, not a leak); running it again" \
            "(try $rtry of 3)"
    done
    rm -f "$rlog" "$rlog.rc"
    return "$rrc"
}
for t in "$build"/tests/test_*; do
    [ -x "$t" ] || continue
    n=$((n + 1))
    name=$(basename "$t")
    echo "== $name"
    run_once_more "$name" "$t"
    rc=$?
    # 77: every test skipped, for want of a GL back end (tests/util.h)
    if [ $rc = 77 ]; then
        echo "$name: skipped: no GL back end"
        skipped="$skipped $name"
    elif [ $rc != 0 ]; then
        failed="$failed $name"
    fi
done
# The CPU reference renderer under valgrind as well (not with the
# sanitizers, which it cannot run beside).
if [ "${SANITIZE:-0}" != 1 ]; then
    n=$((n + 1))
    echo "== valgrind test_reference"
    if ! command -v valgrind >/dev/null 2>&1; then
        echo "valgrind is missing (make deps installs it)"
        failed="$failed valgrind"
    elif ! valgrind -q --error-exitcode=1 --leak-check=full \
            "$build/tests/test_reference" >/dev/null; then
        failed="$failed valgrind"
    else
        echo "valgrind: no errors"
    fi
fi
for s in tests/cli_*.sh; do
    [ -f "$s" ] || continue
    n=$((n + 1))
    name=$(basename "$s")
    echo "== $name"
    if ! run_once_more "$name" sh "$s" "$build"; then
        failed="$failed $name"
    fi
done
if [ -n "$failed" ]; then
    echo "FAILED:$failed"
    [ -n "$skipped" ] && echo "skipped (no GL back end):$skipped"
    exit 1
fi
if [ -n "$skipped" ]; then
    echo "skipped: no GL back end:$skipped (not run, not passed)"
    echo "the other test programs passed"
    exit 0
fi
echo "all $n test programs passed"
