#!/usr/bin/env bash
# Sets up, then runs the main job on the embedded default: a rigid and a soft run at the
# smoke scale (SQLite under results/), then the rigid-vs-soft comparison report of the
# database those runs trained into (tables on stdout; files and the page report/report.html
# beside the database: results/report/report.html by default).
# Pass another scale or overrides as arguments, e.g. `bash scripts/main.sh scale=quick`;
# a first argument --latest sets up the newest versions the ranges allow (not the lock).
set -euo pipefail
cd "$(dirname "$0")/.."
setup_args=()
if [ "${1:-}" = --latest ]; then setup_args=(--latest); shift; fi
bash scripts/setup.sh "${setup_args[@]}"
db_url=$(.venv/bin/python -m lunarexp.cli.database "$@")
.venv/bin/lunarexp -m contact=rigid,soft "$@"
.venv/bin/lunarexp-report --db "$db_url" --html
