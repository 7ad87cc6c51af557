#!/usr/bin/env bash
# Start (or reuse) a throw-away PostgreSQL server for the lunarexp test suite.
#
# Prints one line on stdout, meant for eval:
#   eval "$(bash .ci/postgres.sh)"
#   -> export LUNAREXP_TEST_PG_URL=postgresql+psycopg://lunarexp:<password>@127.0.0.1:5433/lunarexp_test
# Everything else goes to stderr. Idempotent: a second call finds the running server and
# only prints the line again. Knobs: LUNAREXP_PG_PORT (5433), LUNAREXP_PG_DIR
# (/tmp/lunarexp-pg). Listens on 127.0.0.1 only; the role may create databases because
# the tests make one database per test.
set -euo pipefail

PORT="${LUNAREXP_PG_PORT:-5433}"
DIR="${LUNAREXP_PG_DIR:-/tmp/lunarexp-pg}"
ROLE=lunarexp
# A password no path or name contains, so a test can search a run's artifacts for it.
PASSWORD=lx-secret-5e1b9c
DB=lunarexp_test
log() { echo "postgres.sh: $*" >&2; }

find_bindir() {
    local pg_config
    for pg_config in /usr/lib/postgresql/*/bin/pg_config; do
        [ -x "$pg_config" ] && dirname "$pg_config"
    done | sort -V | tail -n 1
}

BINDIR="$(find_bindir)"
if [ -z "$BINDIR" ]; then
    log "installing Debian's postgresql"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >&2
    apt-get install -y -qq postgresql >&2
    BINDIR="$(find_bindir)"
fi

# Run as the postgres user: initdb and postgres refuse to run as root.
as_pg() {
    if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

if ! as_pg "$BINDIR/pg_ctl" -D "$DIR/data" status >/dev/null 2>&1; then
    if [ ! -s "$DIR/data/PG_VERSION" ]; then
        log "initdb into $DIR/data"
        mkdir -p "$DIR"
        [ "$(id -u)" = 0 ] && chown postgres: "$DIR"
        as_pg "$BINDIR/initdb" -D "$DIR/data" -U postgres -A trust -E UTF8 --no-locale >&2
    fi
    log "starting on 127.0.0.1:$PORT"
    as_pg "$BINDIR/pg_ctl" -D "$DIR/data" -l "$DIR/server.log" -w start \
        -o "-p $PORT -c listen_addresses=127.0.0.1 -k $DIR -c fsync=off -c max_connections=200" >&2
fi

psql_admin() { as_pg "$BINDIR/psql" -h 127.0.0.1 -p "$PORT" -U postgres -v ON_ERROR_STOP=1 -qtA "$@"; }
if [ -z "$(psql_admin -c "SELECT 1 FROM pg_roles WHERE rolname = '$ROLE'")" ]; then
    psql_admin -c "CREATE ROLE $ROLE LOGIN CREATEDB PASSWORD '$PASSWORD'" >&2
else
    psql_admin -c "ALTER ROLE $ROLE PASSWORD '$PASSWORD'" >&2
fi
if [ -z "$(psql_admin -c "SELECT 1 FROM pg_database WHERE datname = '$DB'")" ]; then
    psql_admin -c "CREATE DATABASE $DB OWNER $ROLE" >&2
fi

echo "export LUNAREXP_TEST_PG_URL=postgresql+psycopg://$ROLE:$PASSWORD@127.0.0.1:$PORT/$DB"
