#!/bin/sh
# algsurf-view under a virtual X server: a few frames and a screenshot;
# scripted sessions (--script) that turn the surface, move a slider, type
# a broken equation and a good one, reload the watched file broken and
# mended, and use kiosk mode, checked on their screenshots (one against
# algsurf-render); and the exit status without a display, for a bad
# equation, a bad script and a screenshot that cannot be written.
#   sh tests/cli_view.sh BUILD_DIR
set -u
build=${1:-build}
view=$build/algsurf-view
render=$build/algsurf-render
imgcmp=$build/tests/imgcmp
top=$(cd "$(dirname "$0")/.." && pwd)
if ! command -v xvfb-run >/dev/null 2>&1; then
    echo "cli_view: xvfb-run is missing (make deps installs xvfb and xauth)"
    exit 1
fi
for p in "$view" "$render" "$imgcmp"; do
    if [ ! -x "$p" ]; then
        echo "cli_view: $p is not built"
        exit 1
    fi
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# A hung window must not hang the test.
limit=""
command -v timeout >/dev/null 2>&1 && limit="timeout 20"
failed=0

bad() {
    echo "cli_view: FAIL: $*"
    failed=1
}

# lsan_retry ERR CMD...: run CMD, its stderr into ERR; CMD's exit status.
# A run that failed only because LeakSanitizer's stop-the-world tracer
# crashed at the process's exit (the sanitizer runtime's fault, not a
# leak: tests/run.sh, run_once_more) runs again, at most twice. Retried
# per viewer process, since a whole cli_view.sh run starts dozens of them
# and the crash struck one or two of them in some sanitizer runs.
lsan_retry() {
    lerr=$1
    shift
    ltry=1
    while :; do
        "$@" 2>"$lerr"
        lrc=$?
        if [ "$lrc" -eq 0 ] || [ "$ltry" -ge 3 ] ||
            ! grep -q "LeakSanitizer has encountered a fatal error" "$lerr" ||
            grep -q "LeakSanitizer: detected memory leaks" "$lerr"; then
            return "$lrc"
        fi
        ltry=$((ltry + 1))
        echo "cli_view: $(basename "$lerr" .err): LeakSanitizer's tracer" \
            "crashed at exit; running it again (try $ltry of 3)" >&2
    done
}

# "WIDTH HEIGHT IDAT_BYTES" of a PNG file, or a word saying what is wrong.
png_info() {
    od -An -tu1 -v "$1" | awk '
        { for (i = 1; i <= NF; i++) b[n++] = $i + 0 }
        function be32(p) {
            return ((b[p] * 256 + b[p + 1]) * 256 + b[p + 2]) * 256 + b[p + 3]
        }
        END {
            sig = ""
            for (i = 0; i < 8; i++) sig = sig " " b[i]
            if (n < 33 || sig != " 137 80 78 71 13 10 26 10") {
                print "not-a-png"; exit
            }
            p = 8; idat = 0; w = -1
            while (p + 12 <= n) {
                len = be32(p)
                type = b[p + 4] " " b[p + 5] " " b[p + 6] " " b[p + 7]
                if (type == "73 72 68 82") {
                    w = be32(p + 8); h = be32(p + 12)
                }
                if (type == "73 68 65 84") idat += len
                if (type == "73 69 78 68") {
                    if (w < 0) print "no-IHDR"; else print w, h, idat
                    exit
                }
                p += 12 + len
            }
            print "truncated"
        }'
}

# shot NAME ARGS...: render 3 frames at 160x120 under Xvfb into
# $tmp/NAME.png; set idat to the size of its image data.
shot() {
    name=$1
    shift
    lsan_retry "$tmp/$name.err" $limit xvfb-run -a -f "$tmp/$name.xauth" \
        -s "-screen 0 640x480x24" "$view" "$@" \
        --size 160x120 --frames 3 --screenshot "$tmp/$name.png"
    rc=$?
    if [ "$rc" -ne 0 ]; then
        bad "$name: exit status $rc, not 0: $(cat "$tmp/$name.err")"
        return 1
    fi
    if [ ! -f "$tmp/$name.png" ]; then
        bad "$name: no screenshot written"
        return 1
    fi
    info=$(png_info "$tmp/$name.png")
    case "$info" in
        "160 120 "*) ;;
        *) bad "$name: screenshot is not a 160x120 PNG: $info"; return 1 ;;
    esac
    idat=${info##* }
}

# The sphere, and the same view of nothing (a constant equation): the
# background alone is one flat colour and compresses to a few hundred
# bytes, the shaded sphere to several times that.
if shot sphere surfaces/sphere.surf && sphere=$idat &&
   shot empty surfaces/sphere.surf --equation 1 && empty=$idat; then
    if [ "$sphere" -le $((4 * empty)) ]; then
        bad "the sphere is not visible: image data $sphere bytes, the" \
            "background alone $empty bytes"
    fi
fi

# A jsurf file and a surf script open as they are.
shot jsurf tests/jsurf/transform.jsurf
shot pic tests/pic/lights.pic

# expect NAME STATUS ARGS...: run without any display, check the status and
# that a message came on stderr.
expect() {
    name=$1 want=$2
    shift 2
    lsan_retry "$tmp/$name.err" env -u DISPLAY -u WAYLAND_DISPLAY $limit \
        "$view" "$@"
    rc=$?
    if [ "$rc" -ne "$want" ]; then
        bad "$name: exit status $rc, not $want: $(cat "$tmp/$name.err")"
    elif ! grep -q "^algsurf-view: " "$tmp/$name.err"; then
        bad "$name: no 'algsurf-view:' message on stderr"
    fi
}

. "$top/tests/view_sessions.sh"

expect no-display 3 surfaces/sphere.surf --frames 1 \
    --screenshot "$tmp/no-display.png"
grep -qi "display" "$tmp/no-display.err" ||
    bad "no-display: the message does not name the display"
[ -f "$tmp/no-display.png" ] && bad "no-display: a screenshot was written"
expect bad-equation 2 --equation 'x +' --frames 1
expect unwritable 4 surfaces/sphere.surf --screenshot "$tmp/none/x.png"
printf 'wait-refined\nrotat 1 2\n' >"$tmp/bad.script"
expect bad-script 1 surfaces/sphere.surf --script "$tmp/bad.script"
grep -q "bad.script:2: unknown step 'rotat'" "$tmp/bad-script.err" ||
    bad "bad-script: the message does not name the line: $(cat "$tmp/bad-script.err")"
expect idle-no-kiosk 1 surfaces/sphere.surf --idle-reset 1
expect bad-backend 1 surfaces/sphere.surf --backend vulkan
grep -q "auto, gl or cpu-fast, not 'vulkan'" "$tmp/bad-backend.err" ||
    bad "bad-backend: the message does not list the names"
expect float-caster 1 surfaces/sphere.surf --backend cpu-fast \
    --precision float

[ "$failed" -eq 0 ] && echo "cli_view: ok"
exit "$failed"
