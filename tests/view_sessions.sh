# Scripted sessions of algsurf-view (--script), sourced by tests/cli_view.sh
# (which sets view, render, imgcmp, top, tmp, bad, lsan_retry). Each runs under its own
# virtual X server and is checked on its screenshots with tests/imgcmp.c:
# "differ" means more than 1 % of the region's pixels differ by more than
# 8 in a channel; the comparison with algsurf-render is test_gl's
# golden-image check (at most 0.3 % of the pixels off by more than 8).
W=320 H=240
# Each run gets its own X authority file (-f): xvfb-run then makes no
# temporary directory, whose removal can fail and turn into exit status 5.
abs() { case $1 in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
view=$(abs "$view") render=$(abs "$render") imgcmp=$(abs "$imgcmp")
slimit=""
command -v timeout >/dev/null 2>&1 && slimit="timeout 180"

# session NAME SCREEN ARGS...: run the viewer on script $tmp/NAME.script
# (@T@ in it is $tmp); stdout to $tmp/NAME.out; 1 unless it exits with 0.
session() {
    name=$1 screen=$2
    shift 2
    sed "s|@T@|$tmp|g" "$tmp/$name.script.in" >"$tmp/$name.script"
    lsan_retry "$tmp/$name.err" $slimit xvfb-run -a -f "$tmp/$name.xauth" \
        -s "-screen 0 ${screen}x24" "$view" "$@" \
        --script "$tmp/$name.script" >"$tmp/$name.out"
    rc=$?
    if [ "$rc" -ne 0 ]; then
        bad "$name: exit status $rc, not 0: $(cat "$tmp/$name.err")"
        return 1
    fi
}

# ndiff A B [X Y W H]: pixels of the region that differ.
ndiff() {
    "$imgcmp" diff "$tmp/$1.png" "$tmp/$2.png" ${3:+"$3" "$4" "$5" "$6"}
}

# differ WHAT A B X Y W H: at least 1 % of the region differs.
differ() {
    what=$1
    shift
    n=$(ndiff "$@") || { bad "$what: cannot compare $1 and $2"; return; }
    [ "$n" -ge $(($5 * $6 / 100)) ] ||
        bad "$what: $1 and $2 differ in only $n pixels of $5x$6 at $3,$4"
}

# same WHAT A B X Y W H: no pixel of the region differs.
same() {
    what=$1
    shift
    n=$(ndiff "$@") || { bad "$what: cannot compare $1 and $2"; return; }
    [ "$n" -eq 0 ] || bad "$what: $1 and $2 differ in $n pixels at $3,$4"
}

# The error text's colour (tools/view_overlay.c) drawn at full coverage.
red_pixels() {
    "$imgcmp" near "$tmp/$1.png" 255 115 102 0 $((H - 120)) $W 120
}

# wait_file PATH: until it exists (the viewer writes screenshots whole).
wait_file() {
    i=0
    while [ ! -f "$1" ] && [ $i -lt 600 ]; do
        sleep 0.1
        i=$((i + 1))
    done
}

# ---- A: turn, slider, a broken equation then a good one, resize ----
cat >"$tmp/a.script.in" <<'EOF'
wait-refined
screenshot @T@/a0.png
rotate 40 15
wait-refined
screenshot @T@/a1.png
param mu 1.1
wait-refined
screenshot @T@/a2.png
ui off
screenshot @T@/a2-picture.png
print-camera
ui on
key E
key ENTER
expect-no-error
wait-refined
screenshot @T@/a2-line.png
key E
key END
type  +
key ENTER
expect-error
screenshot @T@/a3.png
key CTRL+U
type x^2 + y^2 + z^2 - 4
key ENTER
expect-no-error
wait-refined
screenshot @T@/a4.png
drag 100 100 200 130 4
wait-refined
resize 240 200
wait-refined
screenshot @T@/a5.png
quit
EOF
if session a 640x480 "$top/surfaces/kummer.surf" --size ${W}x$H; then
    # the picture below the widgets (rows 70..130 are clear of them)
    differ turn a0 a1 0 70 $W 60
    differ slider a1 a2 0 0 $((W / 2)) 50
    differ param a1 a2 0 70 $W 60
    # the file's equation, bindings and continued lines, on one line
    same "the equation field's text applied as it is" a2 a2-line 0 70 $W 60
    same "broken equation: the last good surface stays" a2 a3 0 70 $W 60
    n=$(red_pixels a3)
    [ "$n" -ge 40 ] ||
        bad "broken equation: $n pixels of error text, not 40 or more"
    n=$(red_pixels a4)
    [ "$n" -eq 0 ] || bad "good equation: $n pixels of error text remain"
    differ "good equation" a2 a4 0 70 $W 60
    case $(png_info "$tmp/a5.png") in
        "240 200 "*) ;;
        *) bad "resize: the screenshot is not 240x200" ;;
    esac
    # The full-resolution picture against algsurf-render with the camera
    # and parameters the viewer printed (later settings override).
    cat "$top/surfaces/kummer.surf" "$tmp/a.out" >"$tmp/a2.surf"
    if "$render" "$tmp/a2.surf" --size ${W}x$H -o "$tmp/a2-render.png" \
            2>"$tmp/a2-render.err"; then
        "$imgcmp" golden "$tmp/a2-picture.png" "$tmp/a2-render.png" \
            "$tmp/a2-diff.png" >"$tmp/a2-golden.out" ||
            bad "viewer and algsurf-render differ: $(cat "$tmp/a2-golden.out")"
    else
        bad "algsurf-render: $(cat "$tmp/a2-render.err")"
    fi
fi

# ---- B: the watched file edited into a broken one and back ----
cat >"$tmp/b.script.in" <<'EOF'
wait-refined
screenshot @T@/b0.png
wait-reload
expect-error
screenshot @T@/b1.png
wait-reload
expect-no-error
wait-refined
screenshot @T@/b2.png
quit
EOF
cp "$top/surfaces/kummer.surf" "$tmp/watched.surf"
session b 640x480 "$tmp/watched.surf" --size ${W}x$H &
pid=$!
wait_file "$tmp/b0.png"
# whole files renamed into place, as editors save them
{ cat "$top/surfaces/kummer.surf"; echo "x +"; } >"$tmp/w.new"
mv "$tmp/w.new" "$tmp/watched.surf"
wait_file "$tmp/b1.png"
sed 's/^param: mu 1.3/param: mu 1.1/' "$top/surfaces/kummer.surf" \
    >"$tmp/w.new"
mv "$tmp/w.new" "$tmp/watched.surf"
if wait "$pid"; then
    n=$(red_pixels b1)
    [ "$n" -ge 40 ] || bad "broken file: $n pixels of error text, not 40+"
    same "broken file: the last good surface stays" b0 b1 0 70 $W 60
    n=$(red_pixels b2)
    [ "$n" -eq 0 ] || bad "mended file: $n pixels of error text remain"
    differ "mended file (mu 1.1)" b0 b2 0 70 $W 60
else
    bad "reload session failed"
fi

# ---- C: kiosk mode: gallery (stepping past a surface over the degree
# limit), no saving, the degree limit for typed equations, idle reset ----
mkdir -p "$tmp/kiosk/gallery"
cp "$top/surfaces/sphere.surf" "$tmp/kiosk/gallery/a.surf"
cp "$top/surfaces/barth6.surf" "$tmp/kiosk/gallery/b.surf"
cp "$top/surfaces/chmutov8.surf" "$tmp/kiosk/gallery/c.surf" # over the limit
cat >"$tmp/c.script.in" <<'EOF'
wait-refined
screenshot @T@/c0.png
key P
key [
expect-no-error
wait-refined
screenshot @T@/c1.png
key E
key CTRL+U
type x^8 + y^8 + z^8 - 1
key ENTER
expect-error
key ESCAPE
sleep 8000
wait-refined
screenshot @T@/c2.png
quit
EOF
cd "$tmp/kiosk" || exit 1
session c 320x240 --kiosk --gallery gallery --max-degree 6 --idle-reset 0.1
ok=$?
cd "$OLDPWD" || exit 1
if [ "$ok" -eq 0 ]; then
    differ "kiosk [: past c.surf (degree 8) to b.surf" c0 c1 0 70 $W 60
    same "kiosk idle reset" c0 c2 0 0 $W $H
    ls "$tmp/kiosk" | grep -q '\.png$' && bad "kiosk: P saved a file"
fi

# ---- E: G marks the singular points as algsurf-render does ----
cat >"$tmp/e.script.in" <<'EOF'
ui off
key G
wait-refined
screenshot @T@/e1.png
print-camera
key G
wait-refined
screenshot @T@/e0.png
quit
EOF
if session e 640x480 "$top/surfaces/kummer.surf" --size ${W}x$H; then
    n=$(ndiff e0 e1)
    [ "$n" -ge 10 ] || bad "G: only $n pixels marked on the Kummer quartic"
    cat "$top/surfaces/kummer.surf" "$tmp/e.out" >"$tmp/e.surf"
    if "$render" "$tmp/e.surf" --size ${W}x$H --singularities mark \
            -o "$tmp/e-render.png" 2>"$tmp/e-render.err"; then
        "$imgcmp" golden "$tmp/e1.png" "$tmp/e-render.png" \
            "$tmp/e-diff.png" >"$tmp/e-golden.out" ||
            bad "G: viewer and algsurf-render differ: $(cat "$tmp/e-golden.out")"
    else
        bad "algsurf-render --singularities mark: $(cat "$tmp/e-render.err")"
    fi
fi

# ---- slider ranges: a file's `param: NAME VALUE MIN MAX` sets the
# slider's range ([ steps 1 % of it down); without one, [0, 1] widened to the
# value as in SURFER ----
printf 'param: a 5 0 10\nx^2 + y^2 + z^2 - a/5\n' >"$tmp/ranged.surf"
printf 'param: a 5\nx^2 + y^2 + z^2 - a/5\n' >"$tmp/unranged.surf"
printf 'type [\nprint-camera\nquit\n' >"$tmp/range.script.in"
for f in ranged:4.9 unranged:4.95; do
    rf=${f%%:*} want=${f#*:}
    cp "$tmp/range.script.in" "$tmp/range-$rf.script.in"
    if session "range-$rf" 320x240 "$tmp/$rf.surf" --size 64x64; then
        got=$(sed -n 's/^param: a //p' "$tmp/range-$rf.out")
        awk -v g="$got" -v w="$want" \
            'BEGIN { exit !(g - w < 1e-9 && w - g < 1e-9) }' ||
            bad "slider range ($rf): [ moved a to '$got', not $want"
    fi
done

# ---- F: programs compiled on the renderer's threads, in a context the
# viewer lends it, against all on the window's thread: with every cache
# off, the first frame and the frame after switching to a surface of
# another degree are the same pictures ----
cat >"$tmp/f.script.in" <<'EOF'
wait-refined
ui off
screenshot @T@/f0-NAME.png
key E
key CTRL+U
type x^2 + y^2 + z^2 - 1
key ENTER
expect-no-error
wait-refined
screenshot @T@/f1-NAME.png
print-build
quit
EOF
for t in 0 1; do
    sed "s/NAME/$t/" "$tmp/f.script.in" >"$tmp/f$t.script.in"
    ALGSURF_NO_CACHE=1 MESA_SHADER_CACHE_DISABLE=true \
    ALGSURF_BUILD_THREADS=$t session "f$t" 640x480 \
        "$top/surfaces/kummer.surf" --size 160x120 --backend gl
done
grep -qx "build contexts: 0 made, 0 bound" "$tmp/f0.out" ||
    bad "serial build: $(cat "$tmp/f0.out")"
grep -qx "build contexts: 1 made, 1 bound" "$tmp/f1.out" ||
    bad "the lent build context was not used: $(cat "$tmp/f1.out")"
for k in 0 1; do
    [ -f "$tmp/f$k-0.png" ] && [ -f "$tmp/f$k-1.png" ] &&
        same "frame $k built on a worker" "f$k-0" "f$k-1" 0 0 160 120
done
differ "the switch to the sphere" f0-1 f1-1 0 0 160 120

# ---- G: who draws the frames. --backend gl and cpu-fast (the CPU ray
# caster's frames shown in the window) draw the same picture; auto takes
# the caster where the machine shows no GPU (no DRM render node, no NVIDIA
# device); G (singular points, which only GL marks) hands the frames to
# GL ----
cat >"$tmp/g.script.in" <<'EOF'
wait-refined
ui off
screenshot @T@/g-NAME.png
print-backend
key G
wait-refined
print-backend
quit
EOF
for b in gl cpu-fast auto; do
    sed "s/NAME/$b/" "$tmp/g.script.in" >"$tmp/g-$b.script.in"
    session "g-$b" 640x480 "$top/surfaces/barth6.surf" --size 160x120 \
        --backend "$b"
done
auto=cpu-fast
for node in /dev/dri/renderD* /dev/nvidia0; do
    [ -e "$node" ] && auto=gl
done
for b in gl cpu-fast auto; do
    want=$b
    [ "$b" = auto ] && want=$auto
    [ "$(sed -n 1p "$tmp/g-$b.out")" = "backend: $want" ] ||
        bad "--backend $b: the frame was drawn by" \
            "'$(sed -n 1p "$tmp/g-$b.out")', not $want"
    [ "$(sed -n 2p "$tmp/g-$b.out")" = "backend: gl" ] ||
        bad "--backend $b with G: '$(sed -n 2p "$tmp/g-$b.out")', not gl"
done
if [ -f "$tmp/g-gl.png" ] && [ -f "$tmp/g-cpu-fast.png" ]; then
    "$imgcmp" golden "$tmp/g-cpu-fast.png" "$tmp/g-gl.png" \
        "$tmp/g-diff.png" >"$tmp/g-golden.out" ||
        bad "the caster's frame and GL's differ: $(cat "$tmp/g-golden.out")"
fi

# ---- D: refusals that need a window ----
# xexpect NAME STATUS WORD ARGS...: under Xvfb, the exit status and, for
# a failure, a message with WORD in it.
xexpect() {
    name=$1 want=$2 word=$3
    shift 3
    lsan_retry "$tmp/$name.err" $slimit xvfb-run -a -f "$tmp/$name.xauth" \
        -s "-screen 0 640x480x24" "$view" "$@" >/dev/null
    rc=$?
    if [ "$rc" -ne "$want" ]; then
        bad "$name: exit status $rc, not $want: $(cat "$tmp/$name.err")"
    elif [ "$want" -ne 0 ] &&
        ! grep -q "^algsurf-view: .*$word" "$tmp/$name.err"; then
        bad "$name: no message about '$word': $(cat "$tmp/$name.err")"
    fi
}
printf 'wait-refined\nexpect-error\n' >"$tmp/expect.script"
xexpect expect-fails 5 "expect-error: the window shows no error" \
    "$top/surfaces/sphere.surf" --size 64x64 --script "$tmp/expect.script"
printf 'quit\n' >"$tmp/quit.script"
ALGSURF_FONT=$tmp/none.ttf xexpect no-font 3 "ALGSURF_FONT: .*none.ttf" \
    "$top/surfaces/sphere.surf" --size 64x64 --script "$tmp/quit.script"
ALGSURF_FONT=$tmp/none.ttf xexpect no-font-no-ui 0 "" \
    "$top/surfaces/sphere.surf" --size 64x64 --no-ui \
    --script "$tmp/quit.script"
printf 'not a font\n' >"$tmp/bad.ttf"
ALGSURF_FONT=$tmp/bad.ttf xexpect bad-font 3 "bad.ttf: FreeType cannot read" \
    "$top/surfaces/sphere.surf" --size 64x64 --script "$tmp/quit.script"
