#!/bin/sh
# The report viewer in headless Chromium (tests/it/browser.rs): installs
# Debian's chromium and chromium-driver with apt-get when they are
# missing, then runs the test with MISLAB_BROWSER_REQUIRED=1 so that it
# fails rather than skips. Without apt-get (and without the browser) it
# says so in one line and exits 0. Usage: tests/browser/run.sh
set -eu
cd "$(dirname "$0")/../.."
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
    if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
        # a fresh machine may have no package lists yet: update once, then install
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium chromium-driver >&2 \
            || { apt-get update >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium chromium-driver >&2; }
    else
        echo "browser test skipped: chromium/chromedriver missing and apt-get unavailable (need root)"
        exit 0
    fi
fi
MISLAB_BROWSER_REQUIRED=1 exec cargo test --release --test it browser:: -- --nocapture
