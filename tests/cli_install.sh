#!/bin/sh
# make install into a temporary DESTDIR: every file in its place (programs,
# both libraries with the soname, header, algsurf.pc, man pages that man(1)
# formats without warnings, the gallery); examples/render_png.c built with
# pkg-config against the installed tree, linked both dynamically (and run
# against the installed libalgsurf.so.0) and statically (pkg-config
# --static), its image equal to algsurf-render's; then make uninstall
# removes every file install wrote and nothing else.
#   sh tests/cli_install.sh BUILD_DIR
set -u
build=${1:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
case $build in
    /*) render=$build/algsurf-render ;;
    *) render=$PWD/$build/algsurf-render ;;
esac
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
dest=$tmp/dest
prefix=/opt/algsurf-test
failed=0

bad() {
    echo "cli_install: FAIL: $*"
    failed=1
}

for tool in pkg-config readelf compare; do
    command -v $tool >/dev/null 2>&1 || {
        echo "cli_install: $tool is missing (make deps)"; exit 1; }
done
# Built the same way as the library (sanitizers need their runtime).
san=""
[ "${SANITIZE:-0}" = 1 ] && san="-fsanitize=address,undefined"

# A file that is not the project's, which uninstall must leave alone.
mkdir -p "$dest$prefix/bin"
echo keep >"$dest$prefix/bin/other-program"

if ! make -s -C "$top" install BUILD="$build" SANITIZE="${SANITIZE:-0}" \
        DESTDIR="$dest" PREFIX="$prefix" >"$tmp/log" 2>&1; then
    bad "make install failed:"; cat "$tmp/log"; exit 1
fi
root=$dest$prefix
find "$root" \( -type f -o -type l \) | sed "s|^$root/||" | sort >"$tmp/files"

version=$(sed -n 's/^#define AS_VERSION "\(.*\)"/\1/p' "$top/src/algsurf.h")
major=${version%%.*}

# ---- what is where ----
for f in bin/algsurf-render bin/algsurf-view lib/libalgsurf.a \
         lib/libalgsurf.so.$version lib/pkgconfig/algsurf.pc include/algsurf.h \
         share/man/man1/algsurf-render.1 share/man/man1/algsurf-view.1 \
         share/algsurf/surfaces/sphere.surf; do
    [ -e "$root/$f" ] || bad "$f is not installed"
done
[ "$(readlink "$root/lib/libalgsurf.so.$major")" = libalgsurf.so.$version ] ||
    bad "lib/libalgsurf.so.$major is not a link to libalgsurf.so.$version"
[ "$(readlink "$root/lib/libalgsurf.so")" = libalgsurf.so.$major ] ||
    bad "lib/libalgsurf.so is not a link to libalgsurf.so.$major"
readelf -d "$root/lib/libalgsurf.so.$version" |
    grep -q "SONAME.*\[libalgsurf\.so\.$major\]" ||
    bad "the soname is not libalgsurf.so.$major"
# FLINT only in the certified module, which the programs open when asked.
[ -e "$root/lib/algsurf/libalgsurf-exact.so" ] ||
    bad "lib/algsurf/libalgsurf-exact.so is not installed"
for f in bin/algsurf-render lib/libalgsurf.so.$version; do
    readelf -d "$root/$f" | grep -q 'NEEDED.*flint' &&
        bad "$f links FLINT (only the certified module may)"
done
readelf -d "$root/lib/algsurf/libalgsurf-exact.so" | grep -q 'NEEDED.*flint' ||
    bad "the certified module does not link FLINT"
n_src=$(ls "$top"/surfaces/*.surf | wc -l)
n_inst=$(ls "$root"/share/algsurf/surfaces/*.surf | wc -l)
[ "$n_src" = "$n_inst" ] || bad "$n_inst of $n_src gallery files installed"
for h in "$top"/src/algsurf*.h; do
    cmp -s "$h" "$root/include/$(basename "$h")" ||
        bad "include/$(basename "$h") differs from src/"
done
# Every installed program has its man page, and man formats each cleanly.
for p in "$root"/bin/algsurf-*; do
    [ -f "$root/share/man/man1/$(basename "$p").1" ] ||
        bad "no man page for $(basename "$p")"
done
if command -v man >/dev/null 2>&1; then
    for m in "$root"/share/man/man1/*.1; do
        out=$(MANWIDTH=80 LC_ALL=C.UTF-8 man --warnings -l "$m" 2>&1 >/dev/null)
        [ -z "$out" ] || bad "man $(basename "$m"): $out"
        MANWIDTH=80 man -l "$m" 2>/dev/null | grep -q "^NAME" ||
            bad "man $(basename "$m") shows no NAME section"
        grep -q "^\.TH .* \"algsurf $version\"" "$m" ||
            bad "man $(basename "$m") does not name version $version"
    done
else
    bad "man is missing (make deps installs man-db)"
fi

# ---- the example, built with pkg-config against the installed tree ----
export PKG_CONFIG_PATH="$root/lib/pkgconfig" PKG_CONFIG_SYSROOT_DIR="$dest"
pkg-config --exists algsurf || bad "pkg-config does not find algsurf"
[ "$(pkg-config --modversion algsurf)" = "$version" ] ||
    bad "algsurf.pc has another version than algsurf.h"
flags=$(pkg-config --cflags --libs algsurf)
static=$(pkg-config --cflags --static --libs algsurf |
         sed 's/-lalgsurf\b/-l:libalgsurf.a/')
# Only the installed header: the example is compiled outside the tree.
cp "$top/examples/render_png.c" "$tmp/"
cd "$tmp" || exit 1
# shellcheck disable=SC2086
cc -std=c11 -Wall -Wextra -Werror $san render_png.c $flags -o dyn 2>"$tmp/cc" ||
    { bad "the example does not build against the shared library:"; cat "$tmp/cc"; }
# A program on the shared library finds the module in algsurf/ beside it.
cat >exact.c <<'EOF_C'
#include <algsurf.h>
#include <stdio.h>
int main(void)
{
    as_scene s;
    double w[16];
    unsigned char st[16];
    as_scene_init(&s);
    if (as_scene_set_equation(&s, "x^2 + y^2 + z^2 - 1", "eq") != AS_OK ||
        as_scene_compile(&s) != AS_OK ||
        as_exact_render(&s, 4, 4, NULL, w, NULL, NULL, st, NULL) != AS_OK) {
        fprintf(stderr, "%s\n", as_error_message());
        return 1;
    }
    printf("%d\n", st[5] == AS_EXACT_HIT && w[5] > 0);
    as_scene_free(&s);
    return 0;
}
EOF_C
# shellcheck disable=SC2086
cc -std=c11 -Wall -Wextra -Werror $san exact.c $flags -o exact 2>"$tmp/cc" ||
    { bad "a program calling as_exact_render does not build:"; cat "$tmp/cc"; }
# shellcheck disable=SC2086
cc -std=c11 -Wall -Wextra -Werror $san render_png.c $static -o sta 2>"$tmp/cc" ||
    { bad "the example does not link statically:"; cat "$tmp/cc"; }
surf=$root/share/algsurf/surfaces/kummer.surf
"$render" "$surf" -o ref.png --size 96x96 --backend gl ||
    bad "algsurf-render failed"
# "same pixels": no pixel differs at all (ImageMagick's count of them).
same_pixels() {
    [ "$(compare -metric AE "$1" "$2" null: 2>&1)" = 0 ]
}
# The installed program finds the installed module (../lib/algsurf from
# bin/), wherever the tree was moved to (here: under DESTDIR).
ALGSURF_EXACT_MODULE= "$root/bin/algsurf-render" -e 'x^2 + y^2 + z^2 - 1' \
    -b exact -s 16x16 -o exact.png 2>exact.err ||
    bad "the installed algsurf-render --backend exact failed: $(cat exact.err)"
if [ -x dyn ]; then
    LD_LIBRARY_PATH="$root/lib" ldd ./dyn | grep -q "=> $root/lib/libalgsurf.so.$major " ||
        bad "the example does not load the installed libalgsurf.so.$major"
    LD_LIBRARY_PATH="$root/lib" ./dyn "$surf" dyn.png 96 >dyn.txt ||
        bad "the dynamically linked example failed"
    grep -q "^mu = 1.3 in 1..1.7$" dyn.txt ||
        bad "the example does not print the parameter's range: $(cat dyn.txt)"
    same_pixels dyn.png ref.png || bad "the example's image differs from algsurf-render's"
fi
if [ -x exact ]; then
    out=$(ALGSURF_EXACT_MODULE= LD_LIBRARY_PATH="$root/lib" ./exact 2>&1)
    [ "$out" = 1 ] ||
        bad "as_exact_render through libalgsurf.so: $out (want 1, a hit)"
fi
if [ -x sta ]; then
    readelf -d sta | grep -q 'NEEDED.*libalgsurf' &&
        bad "the static example still needs libalgsurf.so"
    ./sta "$surf" sta.png 96 >/dev/null || bad "the statically linked example failed"
    same_pixels sta.png ref.png || bad "the static example's image differs from algsurf-render's"
fi
cd "$top" || exit 1

# ---- uninstall: every installed file goes, the foreign one stays ----
make -s -C "$top" uninstall BUILD="$build" SANITIZE="${SANITIZE:-0}" \
    DESTDIR="$dest" PREFIX="$prefix" >"$tmp/log" 2>&1 ||
    { bad "make uninstall failed:"; cat "$tmp/log"; }
left=$(find "$root" \( -type f -o -type l \) | sed "s|^$root/||" | sort)
[ "$left" = bin/other-program ] ||
    bad "after uninstall these remain: $(echo "$left" | tr '\n' ' ')"
[ -d "$root/share/algsurf" ] && bad "share/algsurf is left behind"
[ "$failed" = 0 ] && echo "cli_install: $(wc -l <"$tmp/files") files installed, example built and run (shared and static), all removed"
exit $failed
