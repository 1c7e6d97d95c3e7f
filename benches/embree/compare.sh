#!/bin/sh
# mislab's BVH against Embree on identical rays and triangles, 1 thread:
#   benches/embree/compare.sh MISLAB_BIN [ROUNDS] [WORK_DIR]
# For each scene (veach-bidir and a generated 1,002,000-triangle displaced
# sphere) writes 1 M random rays inside the bounds and the triangles, then
# runs ROUNDS (default 3) interleaved rounds of mislab and Embree (each
# round traces all rays once), prints every round, the medians and their
# ratio, of wall-clock rays/s and of rays per CPU second of the tracing
# thread (the robust figure on a loaded machine), and compares the hits
# of both. Needs MISLAB_SCENES (or the
# scene files under ./) for veach-bidir.
set -e
bin=${1:?usage: compare.sh MISLAB_BIN [ROUNDS] [WORK_DIR]}
rounds=${2:-3}
work=${3:-/tmp/mislab-embree}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
embree=$("$here/build.sh" "$work" | tail -1)
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
for scene in veach-bidir/scene-v4.pbrt displaced-sphere:1000000; do
    tag=$(echo "$scene" | tr '/:' '__')
    rays="$work/$tag.rays" tris="$work/$tag.tris"
    "$bin" bench rays --scene "$scene" --rays "$rays" --generate 1000000 --triangles "$tris" >/dev/null
    : >"$work/$tag.m" && : >"$work/$tag.e" && : >"$work/$tag.mc" && : >"$work/$tag.ec"
    for r in $(seq "$rounds"); do
        m=$("$bin" bench rays --scene "$scene" --rays "$rays" --out "$work/$tag.mislab.hits" | grep '^traced')
        e=$("$embree" "$tris" "$rays" "$work/$tag.embree.hits" 1 | grep '^traced')
        echo "$scene round $r: mislab $(echo "$m" | awk '{print $7, "M rays/s,", $(NF-5)}') M rays/CPU s; embree $(echo "$e" | awk '{print $7, "M rays/s,", $(NF-5)}') M rays/CPU s"
        echo "$m" | awk '{print $7}' >>"$work/$tag.m"
        echo "$e" | awk '{print $7}' >>"$work/$tag.e"
        echo "$m" | awk '{print $(NF-5)}' >>"$work/$tag.mc"
        echo "$e" | awk '{print $(NF-5)}' >>"$work/$tag.ec"
    done
    mm=$(median <"$work/$tag.m") em=$(median <"$work/$tag.e")
    mc=$(median <"$work/$tag.mc") ec=$(median <"$work/$tag.ec")
    echo "$scene: median mislab $mm, embree $em M rays/s: $(echo "$mm $em" | awk '{printf "%.3f", $1/$2}')x"
    echo "$scene: median mislab $mc, embree $ec M rays per CPU second: $(echo "$mc $ec" | awk '{printf "%.3f", $1/$2}')x"
    "$bin" bench rays --scene "$scene" --rays "$rays" --compare "$work/$tag.embree.hits" | grep '^compare'
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
