#!/bin/sh
# The default path (--precision auto) against --precision double on the
# GPU, for every surface of surfaces/ and tests/accuracy/ with its own clip,
# the default sphere and a sphere of radius 3, small and without the
# silhouette pass: a quick look for hits on a sheet behind the first one
# (the "behind" column) or hits lost, which fail the row.
#   sh tools/accuracy_sweep.sh BUILD_DIR [SIZE] [algsurf-accuracy options]
# Exit status 5 if a row has a hit behind or lost.
set -e
build=${1:-build}
size=${2:-96}
[ $# -gt 0 ] && shift
[ $# -gt 0 ] && shift
exec "$build/algsurf-accuracy" --reference double --paths gpu --no-aa \
    --no-behind --require 0 --strict -s "${size}x$size" "$@" \
    surfaces/*.surf tests/accuracy/*.surf
