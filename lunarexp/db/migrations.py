"""The versioned schema of the lunarexp record (table ``schema_info``).

:func:`init_db` creates a fresh schema, migrates an older one through :data:`MIGRATIONS`
(one step per version, each in the schema transaction), and refuses a newer one or a
database with lunarexp-like tables but no version; :func:`open_db` is an engine on a
current schema.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager

from sqlalchemy import Connection, Engine, inspect, select, text
from sqlalchemy.exc import DBAPIError

from lunarexp.db.engine import _WRITE_OPTION, make_engine, with_retry
from lunarexp.db.models import LUNAREXP_TABLES, Base, SchemaInfo
from lunarexp.db.moments import rollout_moments_sql
from lunarexp.db.views import create_views

# PostgreSQL advisory lock key serializing schema creation/migration ("lunarexp" in hex-ish).
_PG_SCHEMA_LOCK = 0x1A4A_E790


SCHEMA_VERSION = 8
"""The schema version this code reads and writes."""

Migration = Callable[[Connection], None]


def _add_rollout_moments(conn: Connection) -> None:
    """1 -> 2: table ``rollout_moments``, filled from ``joint_samples``.

    The DDL and column list are spelled out as they were at version 2 (not taken from
    today's models) so that this step stays right when a later version changes the table.
    """
    columns = [
        f"{metric}_{kind}"
        for metric in ("abs_torque", "mech_power", "power_loss", "total_power")
        for kind in ("n", "s", "ss", "max")
    ]
    ddl = ",\n".join(
        f"{name} BIGINT NOT NULL" if name.endswith("_n") else f"{name} FLOAT" for name in columns
    )
    conn.execute(
        text(f"""
        CREATE TABLE rollout_moments (
            rollout_id INTEGER NOT NULL,
            {ddl},
            PRIMARY KEY (rollout_id),
            FOREIGN KEY (rollout_id) REFERENCES rollouts (id) ON DELETE CASCADE
        )
    """)
    )
    names = ", ".join(columns)
    conn.execute(
        text(
            f"INSERT INTO rollout_moments (rollout_id, {names}) "
            f"SELECT rollout_id, {names} FROM "
            f"({rollout_moments_sql('SELECT id FROM rollouts', physics_columns=False)}) m"
        )
    )


def _add_rollout_diverged(conn: Connection) -> None:
    """2 -> 3: column ``rollouts.diverged``; NULL (not recorded) for existing rollouts."""
    conn.execute(text("ALTER TABLE rollouts ADD COLUMN diverged BOOLEAN"))


_V4_COLUMNS = {
    "rollouts": [
        ("start_x_m", "FLOAT"),
        ("start_y_m", "FLOAT"),
        ("start_yaw_rad", "FLOAT"),
        ("friction", "FLOAT"),
        ("path_length_m", "FLOAT"),
        ("bottomed_fraction", "FLOAT"),
        ("power_sampling", "VARCHAR(16)"),
    ],
    "joint_samples": [
        ("torque_abs_mean_nm", "FLOAT"),
        ("torque_abs_max_nm", "FLOAT"),
        ("torque_sq_mean_nm2", "FLOAT"),
        ("power_net_w", "FLOAT"),
    ],
    "foot_samples": [("bottomed", "BOOLEAN")],
}


def _add_fair_comparison_columns(conn: Connection) -> None:
    """3 -> 4: start pose, friction, raw path length, bottomed fraction and power sampling
    of each rollout; physics-rate torque and power means per joint sample; ``bottomed``
    per foot sample. All NULL (not recorded) for existing rows, whose samples were read
    at the end of each control step."""
    for table, columns in _V4_COLUMNS.items():
        for name, sql_type in columns:
            conn.execute(text(f"ALTER TABLE {table} ADD COLUMN {name} {sql_type}"))


_DIALECT_TYPES = {
    "sqlite": ("INTEGER NOT NULL", "JSON", "DATETIME"),
    "postgresql": ("SERIAL NOT NULL", "JSONB", "TIMESTAMP WITH TIME ZONE"),
}
"""Dialect spellings of an id, a JSON and a time column, as migrations write their DDL."""


def _dialect_types(conn: Connection) -> tuple[str, str, str]:
    """(id, JSON, time) column spellings of ``conn``'s dialect (SQLite's for others)."""
    return _DIALECT_TYPES.get(conn.dialect.name, _DIALECT_TYPES["sqlite"])


# The columns rollouts had at version 4, in the order the v5 SQLite table keeps them.
_V4_ROLLOUT_COLUMNS = (
    "id",
    "run_id",
    "scenario",
    '"index"',
    "eval_seed",
    "cmd_vx_m_s",
    "cmd_vy_m_s",
    "cmd_yaw_rate_rad_s",
    "duration_s",
    "dt_s",
    "distance_m",
    "mech_energy_j",
    "total_energy_j",
    "mcot",
    "tracking_error",
    "net_tracking_error",
    "fell",
    "diverged",
    "start_x_m",
    "start_y_m",
    "start_yaw_rad",
    "friction",
    "path_length_m",
    "bottomed_fraction",
    "power_sampling",
    "created_at",
)
_V5_SQLITE_ROLLOUTS = """
    CREATE TABLE rollouts_v5 (
        id INTEGER NOT NULL, run_id INTEGER NOT NULL, scenario VARCHAR(64) NOT NULL,
        "index" INTEGER NOT NULL, eval_seed INTEGER, cmd_vx_m_s FLOAT, cmd_vy_m_s FLOAT,
        cmd_yaw_rate_rad_s FLOAT, duration_s FLOAT, dt_s FLOAT, distance_m FLOAT,
        mech_energy_j FLOAT, total_energy_j FLOAT, mcot FLOAT, tracking_error FLOAT,
        net_tracking_error FLOAT, fell BOOLEAN, diverged BOOLEAN, start_x_m FLOAT,
        start_y_m FLOAT, start_yaw_rad FLOAT, friction FLOAT, path_length_m FLOAT,
        bottomed_fraction FLOAT, power_sampling VARCHAR(16), created_at DATETIME NOT NULL,
        evaluation_id INTEGER,
        PRIMARY KEY (id),
        CONSTRAINT uq_rollouts_evaluation_scenario_index UNIQUE (evaluation_id, scenario, "index"),
        FOREIGN KEY (run_id) REFERENCES runs (id) ON DELETE CASCADE,
        FOREIGN KEY (evaluation_id) REFERENCES evaluations (id) ON DELETE CASCADE
    )
"""
_HOME_EVALUATION_OF_ROLLOUT = (
    "(SELECT e.id FROM evaluations e WHERE e.policy_run_id = rollouts.run_id AND e.home)"
)


def _add_evaluations(conn: Connection) -> None:
    """4 -> 5: table ``evaluations``; ``rollouts.evaluation_id``; one home evaluation per
    run that has rollouts, owning them.

    A back-filled home evaluation takes the run's config, hash, contact, owner and code
    version; it is ``completed`` when the run is, else ``failed`` (its rollouts may be a
    part), and its times are those of its first and last rollout. Rollouts become unique
    per (evaluation, scenario, index) instead of per (run, scenario, index), which holds
    on only for rollouts outside any evaluation. SQLite cannot drop a table constraint, so
    there ``rollouts`` is rebuilt (rows and ids copied; its sample tables keep pointing at
    it: :func:`init_db` runs with SQLite's foreign-key actions off, so dropping the old
    table deletes no samples). DDL spelled out as at version 5.
    """
    dialect = conn.dialect.name
    id_type, json_type, time_type = _dialect_types(conn)
    statuses = ", ".join(
        f"'{s}'" for s in ("pending", "running", "completed", "failed", "interrupted")
    )
    conn.execute(
        text(f"""
        CREATE TABLE evaluations (
            id {id_type}, policy_run_id INTEGER NOT NULL, eval_config {json_type} NOT NULL,
            eval_config_hash VARCHAR(64) NOT NULL, contact VARCHAR(32) NOT NULL,
            home BOOLEAN NOT NULL, overrides {json_type}, status VARCHAR(16) NOT NULL,
            code_version VARCHAR(64), code_commit VARCHAR(40), code_dirty BOOLEAN,
            host VARCHAR(255), pid INTEGER, pid_start_ticks BIGINT,
            created_at {time_type} NOT NULL, started_at {time_type}, finished_at {time_type},
            heartbeat_at {time_type}, error TEXT,
            PRIMARY KEY (id),
            CONSTRAINT ck_evaluations_status CHECK (status IN ({statuses})),
            CONSTRAINT uq_evaluations_run_hash UNIQUE (policy_run_id, eval_config_hash),
            FOREIGN KEY (policy_run_id) REFERENCES runs (id) ON DELETE CASCADE
        )
    """)
    )
    conn.execute(
        text("CREATE UNIQUE INDEX uq_evaluations_home ON evaluations (policy_run_id) WHERE home")
    )
    conn.execute(
        text("""
        INSERT INTO evaluations (policy_run_id, eval_config, eval_config_hash, contact, home,
                                 overrides, status, code_version, code_commit, code_dirty,
                                 host, pid, pid_start_ticks, created_at, started_at,
                                 finished_at, heartbeat_at, error)
        SELECT r.id, r.config, r.config_hash, r.contact, TRUE, '[]',
               CASE WHEN r.status = 'completed' THEN 'completed' ELSE 'failed' END,
               r.code_version, r.code_commit, r.code_dirty, r.host, r.pid, r.pid_start_ticks,
               MIN(ro.created_at), MIN(ro.created_at), MAX(ro.created_at), MAX(ro.created_at),
               CASE WHEN r.status = 'completed' THEN NULL
                    ELSE 'home evaluation of a run that was ' || r.status
                         || ' when the database was migrated to schema 5' END
        FROM runs r JOIN rollouts ro ON ro.run_id = r.id
        GROUP BY r.id
        ORDER BY r.id
    """)
    )
    if dialect == "sqlite":
        conn.execute(text(_V5_SQLITE_ROLLOUTS))
        columns = ", ".join(_V4_ROLLOUT_COLUMNS)
        conn.execute(
            text(
                f"INSERT INTO rollouts_v5 ({columns}, evaluation_id) "
                f"SELECT {columns}, {_HOME_EVALUATION_OF_ROLLOUT} FROM rollouts"
            )
        )
        conn.execute(text("DROP TABLE rollouts"))
        conn.execute(text("ALTER TABLE rollouts_v5 RENAME TO rollouts"))
        problems = conn.execute(text("PRAGMA foreign_key_check(rollouts)")).all()
        if problems:
            raise SchemaError(f"schema 5 migration: rollouts with broken references {problems[:5]}")
    else:
        conn.execute(
            text(
                "ALTER TABLE rollouts ADD COLUMN evaluation_id INTEGER "
                "REFERENCES evaluations (id) ON DELETE CASCADE"
            )
        )
        conn.execute(text(f"UPDATE rollouts SET evaluation_id = {_HOME_EVALUATION_OF_ROLLOUT}"))
        conn.execute(text("ALTER TABLE rollouts DROP CONSTRAINT uq_rollouts_run_scenario_index"))
        conn.execute(
            text(
                "ALTER TABLE rollouts ADD CONSTRAINT "
                "uq_rollouts_evaluation_scenario_index "
                'UNIQUE (evaluation_id, scenario, "index")'
            )
        )
    conn.execute(
        text(
            "CREATE UNIQUE INDEX uq_rollouts_run_scenario_index ON rollouts "
            '(run_id, scenario, "index") WHERE evaluation_id IS NULL'
        )
    )


def _add_run_machine(conn: Connection) -> None:
    """5 -> 6: column ``runs.machine`` (the CPU a run started on); NULL (not recorded) for
    existing runs."""
    _, json_type, _ = _dialect_types(conn)
    conn.execute(text(f"ALTER TABLE runs ADD COLUMN machine {json_type}"))


_RUN_PHYSICS_HZ = {
    "sqlite": "CAST(json_extract(config, '$.contact.physics_hz') AS FLOAT)",
    "postgresql": "CAST(config -> 'contact' ->> 'physics_hz' AS FLOAT)",
}


def _add_run_train_physics_hz(conn: Connection) -> None:
    """6 -> 7: column ``runs.train_physics_hz`` (the physics rate a run trained at). Every
    run recorded before trained at its ``contact.physics_hz``, which fills it."""
    conn.execute(text("ALTER TABLE runs ADD COLUMN train_physics_hz FLOAT"))
    rate = _RUN_PHYSICS_HZ.get(conn.dialect.name, _RUN_PHYSICS_HZ["sqlite"])
    conn.execute(text(f"UPDATE runs SET train_physics_hz = {rate}"))


def _add_views(conn: Connection) -> None:
    """7 -> 8: the views of :mod:`lunarexp.db.views` (``home_rollouts``,
    ``evaluation_rollouts``)."""
    create_views(conn)


MIGRATIONS: dict[int, Migration] = {
    1: _add_rollout_moments,
    2: _add_rollout_diverged,
    3: _add_fair_comparison_columns,
    4: _add_evaluations,
    5: _add_run_machine,
    6: _add_run_train_physics_hz,
    7: _add_views,
}
"""``MIGRATIONS[v]`` migrates a database from version ``v`` to ``v + 1`` inside the
transaction it is given. Version 1 is the first released schema."""


class SchemaError(RuntimeError):
    """The database's schema cannot be used by this version of lunarexp."""


class CorruptDatabaseError(ValueError):
    """A SQLite file that is not a whole database: corrupt, truncated, or another kind of
    file. The message (one line) names the file."""


#: SQLite's result codes for a file that is damaged or is no database at all.
_SQLITE_DAMAGED = ("SQLITE_CORRUPT", "SQLITE_NOTADB")


def init_db(
    engine: Engine,
    *,
    target_version: int = SCHEMA_VERSION,
    migrations: Mapping[int, Migration] = MIGRATIONS,
) -> int:
    """Create, migrate or refuse the schema; returns the version now in the database.

    Safe to call from several processes at once: the check and the DDL run in one write
    transaction (SQLite's write lock, or an advisory lock on PostgreSQL). Raises
    :class:`SchemaError` for a newer version, a missing migration step, or lunarexp-like
    tables without ``schema_info``.
    """

    def run() -> int:
        with _schema_transaction(engine) as conn:
            if conn.dialect.name == "postgresql":
                conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _PG_SCHEMA_LOCK})
            return _init_in_transaction(conn, target_version, migrations)

    return with_retry(run)


@contextmanager
def _schema_transaction(engine: Engine) -> Iterator[Connection]:
    """:func:`begin_write` for schema work; on SQLite with foreign-key enforcement off.

    A migration that rebuilds a SQLite table (the only way to drop a constraint there)
    drops the old one, and with enforcement on that drop would first delete its rows and
    cascade to every child row. SQLite only changes the setting outside a transaction, so
    it is switched on the raw connection before BEGIN and back on after the transaction.
    """
    with engine.connect() as conn:
        sqlite = conn.dialect.name == "sqlite"
        if sqlite:
            conn.connection.driver_connection.execute("PRAGMA foreign_keys = OFF")
        try:
            conn = conn.execution_options(**{_WRITE_OPTION: True})
            with conn.begin():
                yield conn
        finally:
            if sqlite:
                conn.connection.driver_connection.execute("PRAGMA foreign_keys = ON")


def _init_in_transaction(
    conn: Connection, target_version: int, migrations: Mapping[int, Migration]
) -> int:
    tables = set(inspect(conn).get_table_names())
    url = conn.engine.url.render_as_string(hide_password=True)
    if SchemaInfo.__tablename__ not in tables:
        ours = sorted(tables & set(LUNAREXP_TABLES))
        if ours:
            raise SchemaError(
                f"database {url} has tables {ours} but no schema_info table, so its schema "
                "version is unknown; it was not created by lunarexp (or by a pre-release). "
                "Point db.url at a new database file, or move these tables away."
            )
        Base.metadata.create_all(conn)
        create_views(conn)
        conn.execute(SchemaInfo.__table__.insert().values(version=target_version))
        return target_version

    versions = conn.execute(select(SchemaInfo.version)).scalars().all()
    if len(versions) != 1:
        raise SchemaError(f"database {url}: schema_info must hold one row, found {versions}")
    version = versions[0]
    if version > target_version:
        raise SchemaError(
            f"database {url} has schema version {version}, but this lunarexp supports up to "
            f"version {target_version}; upgrade lunarexp (pip install -U lunarexp) to open it"
        )
    for step in range(version, target_version):
        if step not in migrations:
            raise SchemaError(f"database {url}: no migration from schema version {step}")
        migrations[step](conn)
        conn.execute(SchemaInfo.__table__.update().values(version=step + 1))
    return target_version


def open_db(url: str) -> Engine:
    """:func:`make_engine` then :func:`init_db`: an engine on a ready, current schema.

    A SQLite file that SQLite finds damaged while opening it (a bad header, a file
    shorter than its header says, a broken schema page, not a database at all) is
    :class:`CorruptDatabaseError`; nothing is written to it."""
    engine = make_engine(url)
    try:
        init_db(engine)
    except DBAPIError as exc:
        engine.dispose()
        damage = _sqlite_damage(exc)
        if damage is None:
            raise
        path = engine.url.database
        raise CorruptDatabaseError(
            f"SQLite file {path} is corrupt or truncated ({damage}); lunarexp will not use "
            f"it: restore it from a backup, or recover its rows with `sqlite3 {path} .recover`"
        ) from exc
    except Exception:
        engine.dispose()
        raise
    return engine


def _sqlite_damage(exc: DBAPIError) -> str | None:
    """SQLite's own words for a damaged file, when ``exc`` reports one; else None."""
    orig = exc.orig
    name = getattr(orig, "sqlite_errorname", None)
    if name in _SQLITE_DAMAGED:
        return str(orig)
    message = str(orig).lower()
    if name is None and ("malformed" in message or "not a database" in message):
        return str(orig)
    return None
