#!/usr/bin/env bash
# Sets up (scripts/setup.sh), starts a local PostgreSQL for the database tests and a
# one-node SLURM cluster for the scale-out tests (.ci/slurm.sh), installs Chromium for the
# report's browser test, lints with ruff (pyproject.toml's rules; a finding fails the run),
# checks the formatting (`ruff format --check`) and runs the whole test suite. This is the
# README's test command and what .ci/run calls.
# On exit, also on failure or Ctrl-C, it stops the servers it started (.ci/stop.sh); a
# server that was already running before is left running.
#   bash scripts/test.sh [--latest] [pytest arguments]
# --latest sets up the newest versions pyproject.toml allows instead of requirements.lock.
set -euo pipefail
cd "$(dirname "$0")/.."
setup_args=()
if [ "${1:-}" = --latest ]; then setup_args=(--latest); shift; fi
bash scripts/setup.sh "${setup_args[@]}"
alive() { [ -s "$1" ] && kill -0 "$(head -n 1 "$1")" 2>/dev/null; }
started=()
alive "${LUNAREXP_PG_DIR:-/tmp/lunarexp-pg}/data/postmaster.pid" || started+=(postgres)
alive "${LUNAREXP_SLURM_DIR:-/tmp/lunarexp-slurm}/run/slurmctld.pid" || started+=(slurm)
trap 'bash .ci/stop.sh "${started[@]}"' EXIT
if pg_env=$(bash .ci/postgres.sh); then
  eval "$pg_env"
else
  echo "test: PostgreSQL could not start; its database tests will be skipped" >&2
fi
# A one-node SLURM cluster for the scale-out tests; where it cannot start, the script's
# reason is exported and those tests skip with it.
if slurm_env=$(bash .ci/slurm.sh); then
  eval "$slurm_env"
else
  eval "$slurm_env"
  export LUNAREXP_TEST_SLURM_UNAVAILABLE="${LUNAREXP_TEST_SLURM_UNAVAILABLE:-.ci/slurm.sh failed}"
  echo "test: SLURM could not start ($LUNAREXP_TEST_SLURM_UNAVAILABLE); its tests will be skipped" >&2
fi
if ! bash .ci/chromium.sh; then
  echo "test: chromium could not be installed; the report's browser test will be skipped" >&2
fi
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python -m pytest "$@"
