#!/bin/sh
# Install the Debian packages algsurf needs, and only those that are missing.
# Called by `make deps` (and so by `make demo` and `make test`).
set -eu

PKGS="gcc libc6-dev pkg-config libosmesa6-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev \
libglfw3-dev libpng-dev zlib1g-dev libcmocka-dev xvfb xauth clang libclang-rt-14-dev valgrind \
libflint-dev libflint-arb-dev jsurf-alggeo default-jre-headless surf-alggeo surf-alggeo-doc \
imagemagick man-db binutils libfreetype-dev libfontconfig-dev fonts-dejavu-core"
# make bench and make bench-peers: GNU time, gnuplot, surf without X
PKGS="$PKGS time gnuplot-nox surf-alggeo-nox"

if ! command -v dpkg-query >/dev/null 2>&1; then
    # Not a Debian system: trust pkg-config, or say what is missing.
    if pkg-config --exists osmesa egl glfw3 libpng zlib cmocka freetype2 \
            fontconfig 2>/dev/null; then
        exit 0
    fi
    echo "deps: not a Debian system and pkg-config misses some of:" \
         "osmesa egl glfw3 libpng zlib cmocka freetype2 fontconfig; install" \
         "them by hand" >&2
    exit 1
fi

missing=""
for p in $PKGS; do
    status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
    case "$status" in
        *" installed") ;;
        *) missing="$missing $p" ;;
    esac
done
[ -z "$missing" ] && exit 0

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
        echo "deps: missing packages:$missing; run as root or install sudo" >&2
        exit 1
    fi
fi
echo "deps: installing$missing"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $missing
