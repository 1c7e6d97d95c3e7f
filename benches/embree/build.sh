#!/bin/sh
# Installs Embree 3 (Debian bookworm's libembree-dev; Embree 4 is not
# packaged there) and builds the harness next to this script:
#   benches/embree/build.sh [OUT_DIR]   (default: target/embree)
set -e
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-$here/../../target/embree}
mkdir -p "$out"
if [ ! -f /usr/include/embree3/rtcore.h ]; then
    apt-get install -y libembree-dev
fi
cc -O3 -o "$out/embree_rays" "$here/embree_rays.c" -lembree3 -lm
echo "$out/embree_rays"
