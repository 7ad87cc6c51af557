#!/usr/bin/env bash
# Install Debian's Chromium for the report's browser test (tests/report/test_report_html.py
# renders the HTML page headless). Idempotent: when chromium is on PATH it only says so.
# Everything goes to stderr; exit status 0 when chromium is there afterwards.
set -euo pipefail
log() { echo "chromium.sh: $*" >&2; }

if command -v chromium >/dev/null 2>&1; then
    log "found $(command -v chromium)"
    exit 0
fi
log "installing Debian's chromium"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >&2
apt-get install -y -qq chromium >&2
command -v chromium >/dev/null
