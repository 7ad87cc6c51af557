#!/usr/bin/env bash
# Stops the services .ci/postgres.sh and .ci/slurm.sh start, for scripts/test.sh to call on
# exit. Takes the names to stop (postgres, slurm): test.sh passes only those it found not
# running before it started them, so a server the user runs is left alone. Never fails.
#   bash .ci/stop.sh postgres slurm
PG_DIR="${LUNAREXP_PG_DIR:-/tmp/lunarexp-pg}"
SLURM_DIR="${LUNAREXP_SLURM_DIR:-/tmp/lunarexp-slurm}"
log() { echo "stop.sh: $*" >&2; }
as_pg() { if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi; }
stop_pid_file() {  # $1 pid file, $2 name: TERM, then wait up to 10 s
    [ -s "$1" ] || return 0
    local pid; pid="$(cat "$1")"
    kill -0 "$pid" 2>/dev/null || return 0
    log "stopping $2 (pid $pid)"
    kill "$pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.2; done
    kill -9 "$pid" 2>/dev/null || true
}
for what in "$@"; do
    case "$what" in
        postgres)
            for pg_ctl in /usr/lib/postgresql/*/bin/pg_ctl; do
                [ -x "$pg_ctl" ] || continue
                if as_pg "$pg_ctl" -D "$PG_DIR/data" status >/dev/null 2>&1; then
                    log "stopping PostgreSQL ($PG_DIR/data)"
                    as_pg "$pg_ctl" -D "$PG_DIR/data" -m fast -w stop >/dev/null 2>&1 || true
                fi
            done ;;
        slurm)
            stop_pid_file "$SLURM_DIR/run/slurmd.pid" slurmd
            stop_pid_file "$SLURM_DIR/run/slurmctld.pid" slurmctld
            stop_pid_file "$SLURM_DIR/run/slurmdbd.pid" slurmdbd
            stop_pid_file /run/mysqld/mysqld.pid mariadbd
            stop_pid_file /run/munge/munged.pid munged ;;
        *) log "unknown service $what (expected postgres, slurm)" ;;
    esac
done
exit 0
