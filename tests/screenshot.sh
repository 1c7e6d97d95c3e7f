#!/bin/sh
# Screenshot of an experiment report in headless Chromium (not run by
# `cargo test`). Usage:
#   tests/screenshot.sh [results/X] [out.png]
# Without a folder, writes the synthetic store of tests/it/plot/ (with its
# plots) under a temporary directory and shoots that. Installs Debian's
# `chromium` with apt-get when it is missing and we are root.
set -eu
cd "$(dirname "$0")/.."

dir=${1:-}
out=${2:-screenshot.png}
if [ -z "$dir" ]; then
    tmp=$(mktemp -d)
    MISLAB_PLOT_OUT="$tmp" cargo test --release --test it -- --ignored plot::synthetic_store_for_screenshot >&2
    dir="$tmp/results/synthetic"
fi
[ -f "$dir/report.html" ] || { echo "no $dir/report.html (run: mislab plot $dir)" >&2; exit 1; }

browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get install -y --no-install-recommends chromium >&2
        browser=$(command -v chromium)
    else
        echo "chromium not found; install Debian's chromium package" >&2
        exit 1
    fi
fi

profile=$(mktemp -d)
report=$(cd "$dir" && pwd)/report.html
case "$out" in /*) ;; *) out="$(pwd)/$out" ;; esac
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run \
    --user-data-dir="$profile" --hide-scrollbars \
    --screenshot="$out" --window-size=1280,2000 "file://$report" >&2
rm -rf "$profile"
[ -s "$out" ] || { echo "no screenshot written" >&2; exit 1; }
echo "$out"
