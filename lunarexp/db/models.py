"""ORM tables of the lunarexp record.

Table and column names are an interface: users write SQL against them. Conventions:
times are UTC and timezone-aware in Python (SQLite stores them as ISO text without an
offset, PostgreSQL as ``timestamptz``); SI units, named in the column (``torque_nm``,
``cmd_yaw_rate_rad_s``); sample rows are long (one row per rollout x step x joint/foot),
keyed by a composite primary key, so they need no surrogate id and a query by
``rollout_id`` reads one contiguous key range.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    CheckConstraint,
    Column,
    DateTime,
    Float,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    Integer,
    String,
    Table,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column
from sqlalchemy.types import TypeDecorator

RUN_STATUSES = ("pending", "running", "completed", "failed", "interrupted")
JOINT_KINDS = ("yaw", "pitch", "knee")
SAMPLE_METRICS = ("abs_torque", "mech_power", "power_loss", "total_power")
"""Metrics of ``rollout_moments``: |torque_nm| and power_loss_w over joint samples (per
joint); per-step sums over joints of power_mech_w and of power_mech_w + power_loss_w
(per robot)."""
MOMENT_KINDS = ("n", "s", "ss", "max")
"""Suffixes of a metric's ``rollout_moments`` columns: count, sum, sum of squares, max."""


def utc_now() -> datetime:
    """The current time, UTC, timezone-aware."""
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """A datetime stored as UTC and always read back timezone-aware.

    SQLite has no timezone type, so naive values read from it are UTC by construction;
    aware values are converted to UTC before they are written.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError(f"naive datetime {value!r}: lunarexp stores UTC-aware times")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            return value.replace(tzinfo=UTC)
        return value.astimezone(UTC)


# JSONB on PostgreSQL so users can index and query inside configs; JSON text elsewhere.
JSONDoc = JSON().with_variant(JSONB(), "postgresql")


class Base(DeclarativeBase):
    type_annotation_map = {
        datetime: UTCDateTime(),
        dict[str, Any]: JSONDoc,
    }


class SchemaInfo(Base):
    """One row: the schema version of this database (see ``migrations.SCHEMA_VERSION``)."""

    __tablename__ = "schema_info"

    version: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)


class ClaimColumns:
    """The columns of a claimed row (:mod:`lunarexp.db.claims`), declared once for ``runs``
    and ``evaluations``: its owner (``host``, ``pid``, and ``pid_start_ticks``, the owner's
    start time in clock ticks after boot, Linux ``/proc/<pid>/stat`` field 22, to tell a
    live owner from a new process that reuses its pid), when it was created, claimed,
    finished and last heard from, and the error it ended with.

    SQLAlchemy puts a mixin's columns after the table's own: the columns of ``runs`` that
    follow these in its DDL carry ``sort_order=1`` to stay there.
    """

    host: Mapped[str | None] = mapped_column(String(255))
    pid: Mapped[int | None] = mapped_column(Integer)
    pid_start_ticks: Mapped[int | None] = mapped_column(BigInteger)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    heartbeat_at: Mapped[datetime | None]
    error: Mapped[str | None] = mapped_column(Text)


class Run(ClaimColumns, Base):
    """One training run, identified by the sha256 of its resolved config.

    ``code_version`` is ``code_commit`` plus ``"-dirty"`` when the work tree had
    uncommitted changes; ``machine`` the CPU the run was started on
    (:func:`lunarexp.db.provenance.machine`: a seed fixes a training on one CPU, not
    across CPUs; NULL for runs recorded before schema 6). Owner and times:
    :class:`ClaimColumns`.
    """

    __tablename__ = "runs"
    __table_args__ = (
        CheckConstraint(
            "status IN (" + ", ".join(f"'{s}'" for s in RUN_STATUSES) + ")",
            name="ck_runs_status",
        ),
        Index("ix_runs_status", "status"),
        Index("ix_runs_study", "study_name", "trial_number"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    config_hash: Mapped[str] = mapped_column(String(64), unique=True)
    contact: Mapped[str] = mapped_column(String(32))
    seed: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(16))
    config: Mapped[dict[str, Any]]
    code_version: Mapped[str | None] = mapped_column(String(64))
    code_commit: Mapped[str | None] = mapped_column(String(40))
    code_dirty: Mapped[bool | None] = mapped_column(Boolean)
    package_versions: Mapped[dict[str, Any] | None]
    machine: Mapped[dict[str, Any] | None]
    # after the ClaimColumns (sort_order=1)
    parent_run_id: Mapped[int | None] = mapped_column(
        ForeignKey("runs.id", ondelete="SET NULL"), sort_order=1
    )
    artifact_dir: Mapped[str | None] = mapped_column(String(1024), sort_order=1)
    last_checkpoint_iteration: Mapped[int | None] = mapped_column(Integer, sort_order=1)
    study_name: Mapped[str | None] = mapped_column(String(255), sort_order=1)
    trial_number: Mapped[int | None] = mapped_column(Integer, sort_order=1)
    train_physics_hz: Mapped[float | None] = mapped_column(Float, sort_order=1)
    """The physics rate the run trained at, Hz (``physics.train_rate_fraction`` x
    ``contact.physics_hz``; its evaluations run at ``contact.physics_hz``)."""


class Evaluation(ClaimColumns, Base):
    """One evaluation of a stored policy: the policy of run ``policy_run_id`` walking the
    evaluation scenarios under ``eval_config``, and the rollouts it wrote.

    ``eval_config`` is the run's own resolved config with the evaluation's ``overrides``
    applied (a Hydra override list such as ``["contact=soft"]``: another contact model,
    soil, terrain, friction, traversal count), ``contact`` its contact preset's name and
    ``eval_config_hash`` its config hash; an evaluation is keyed by (policy run, hash), so
    a completed one is served from the database instead of being recomputed. The
    evaluation a run does right after training is its ``home`` evaluation (no overrides:
    the ground it was trained on; at most one per run); the report's per-run tables read
    home rollouts only. Status, owner and times (:class:`ClaimColumns`) and code version
    mean what they mean for :class:`Run`. The rollouts of an evaluation that is not
    ``completed`` are incomplete: they are deleted when it is claimed again.
    """

    __tablename__ = "evaluations"
    __table_args__ = (
        CheckConstraint(
            "status IN (" + ", ".join(f"'{s}'" for s in RUN_STATUSES) + ")",
            name="ck_evaluations_status",
        ),
        UniqueConstraint("policy_run_id", "eval_config_hash", name="uq_evaluations_run_hash"),
        Index(
            "uq_evaluations_home",
            "policy_run_id",
            unique=True,
            sqlite_where=text("home"),
            postgresql_where=text("home"),
        ),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    policy_run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    eval_config: Mapped[dict[str, Any]]
    eval_config_hash: Mapped[str] = mapped_column(String(64))
    contact: Mapped[str] = mapped_column(String(32))
    home: Mapped[bool] = mapped_column(Boolean)
    overrides: Mapped[list[str] | None] = mapped_column(JSONDoc)
    status: Mapped[str] = mapped_column(String(16))
    code_version: Mapped[str | None] = mapped_column(String(64))
    code_commit: Mapped[str | None] = mapped_column(String(40))
    code_dirty: Mapped[bool | None] = mapped_column(Boolean)


class TrainIteration(Base):
    """Scalars logged once per PPO iteration; ``extra`` holds any other named scalars.

    ``reward_curriculum`` is the curriculum factor in [0, 1]; ``terrain_difficulty`` the
    terrain curriculum level (dimensionless, as the terrain module defines it).
    """

    __tablename__ = "train_iterations"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    iteration: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    mean_reward: Mapped[float | None] = mapped_column(Float)
    mean_episode_length: Mapped[float | None] = mapped_column(Float)
    steps_per_s: Mapped[float | None] = mapped_column(Float)
    iteration_time_s: Mapped[float | None] = mapped_column(Float)
    reward_curriculum: Mapped[float | None] = mapped_column(Float)
    terrain_difficulty: Mapped[float | None] = mapped_column(Float)
    extra: Mapped[dict[str, Any] | None]


class TrainRewardTerm(Base):
    """Mean of one named reward term over one iteration (long format)."""

    __tablename__ = "train_reward_terms"
    __table_args__ = (
        ForeignKeyConstraint(
            ["run_id", "iteration"],
            ["train_iterations.run_id", "train_iterations.iteration"],
            ondelete="CASCADE",
        ),
    )

    run_id: Mapped[int] = mapped_column(Integer, primary_key=True)
    iteration: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    term: Mapped[str] = mapped_column(String(64), primary_key=True)
    value: Mapped[float | None] = mapped_column(Float)


class Rollout(Base):
    """One evaluation traversal of a trained policy (see :class:`Evaluation`).

    Commands are in the body frame (x forward, y left, yaw rate about z up). ``dt_s`` is
    the interval between samples; ``mcot`` the mechanical cost of transport
    (dimensionless). The traversal index within a scenario is the SQL column ``index``
    (quote it in hand-written SQL: ``"index"``); in Python it is ``traversal_index``.
    """

    __tablename__ = "rollouts"
    __table_args__ = (
        UniqueConstraint(
            "evaluation_id", "scenario", "index", name="uq_rollouts_evaluation_scenario_index"
        ),
        Index(
            "uq_rollouts_run_scenario_index",
            "run_id",
            "scenario",
            "index",
            unique=True,
            sqlite_where=text("evaluation_id IS NULL"),
            postgresql_where=text("evaluation_id IS NULL"),
        ),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    scenario: Mapped[str] = mapped_column(String(64))
    traversal_index: Mapped[int] = mapped_column("index", Integer)
    eval_seed: Mapped[int | None] = mapped_column(Integer)
    cmd_vx_m_s: Mapped[float | None] = mapped_column(Float)
    cmd_vy_m_s: Mapped[float | None] = mapped_column(Float)
    cmd_yaw_rate_rad_s: Mapped[float | None] = mapped_column(Float)
    duration_s: Mapped[float | None] = mapped_column(Float)
    dt_s: Mapped[float | None] = mapped_column(Float)
    distance_m: Mapped[float | None] = mapped_column(Float)
    mech_energy_j: Mapped[float | None] = mapped_column(Float)
    total_energy_j: Mapped[float | None] = mapped_column(Float)
    mcot: Mapped[float | None] = mapped_column(Float)
    tracking_error: Mapped[float | None] = mapped_column(Float)
    net_tracking_error: Mapped[float | None] = mapped_column(Float)
    fell: Mapped[bool | None] = mapped_column(Boolean)
    diverged: Mapped[bool | None] = mapped_column(Boolean)
    """The simulation diverged (NaN, MuJoCo instability, runaway speed); the samples stop
    at the last step before it. NULL for rollouts written before schema version 3."""
    start_x_m: Mapped[float | None] = mapped_column(Float)
    """Base position at the start of the traversal, world frame (schema 4; NULL before)."""
    start_y_m: Mapped[float | None] = mapped_column(Float)
    start_yaw_rad: Mapped[float | None] = mapped_column(Float)
    """Base heading at the start, about z up, from the world x axis."""
    friction: Mapped[float | None] = mapped_column(Float)
    """Sliding friction coefficient of this traversal's foot contact (rigid) or of the
    ground under the soil (soft)."""
    path_length_m: Mapped[float | None] = mapped_column(Float)
    """Raw polyline length of the control-rate base path, sway included (``distance_m``
    is the measure the tables use; see :mod:`lunarexp.analysis.metrics`)."""
    bottomed_fraction: Mapped[float | None] = mapped_column(Float)
    """Fraction of foot samples that touched the rigid ground under the soil (soft);
    0 on rigid ground."""
    power_sampling: Mapped[str | None] = mapped_column(String(16))
    """How the joint samples' torque and power were read: ``physics`` (interval means
    over the physics substeps of each control step) or ``step_end`` (one reading at the
    end of each control step, the report's reading). NULL before schema 4 (step end)."""
    evaluation_id: Mapped[int | None] = mapped_column(
        ForeignKey("evaluations.id", ondelete="CASCADE")
    )
    """The evaluation that wrote this rollout (schema 5); ``run_id`` is always the run
    whose policy walked. NULL only for rollouts written outside any evaluation, which
    count as their run's home rollouts and are unique per (run, scenario, index)."""
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class JointSample(Base):
    """One joint at one step of a rollout.

    ``torque_nm`` and ``qdot_rad_s`` are read at the end of the control step. The other
    columns depend on the rollout's ``power_sampling``: with ``physics`` they are interval
    means over the control step's physics substeps (``power_mech_w`` = mean of
    max(tau qdot, 0), ``power_net_w`` = mean of tau qdot, ``torque_sq_mean_nm2`` = mean of
    tau^2, ``torque_abs_max_nm`` the peak |tau|); with ``step_end`` they are the step-end
    values. ``power_loss_w`` is the drive's loss model evaluated on those means (it is
    linear in tau^2 and in P_mech). WITHOUT ROWID on SQLite: the table is its
    primary-key B-tree, clustered by rollout.
    """

    __tablename__ = "joint_samples"
    __table_args__ = (
        CheckConstraint(
            "joint_kind IN (" + ", ".join(f"'{k}'" for k in JOINT_KINDS) + ")",
            name="ck_joint_samples_kind",
        ),
        {"sqlite_with_rowid": False},
    )

    rollout_id: Mapped[int] = mapped_column(
        ForeignKey("rollouts.id", ondelete="CASCADE"), primary_key=True
    )
    step: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    joint: Mapped[str] = mapped_column(String(32), primary_key=True)
    joint_kind: Mapped[str] = mapped_column(String(8))
    torque_nm: Mapped[float | None] = mapped_column(Float)
    qdot_rad_s: Mapped[float | None] = mapped_column(Float)
    power_mech_w: Mapped[float | None] = mapped_column(Float)
    power_loss_w: Mapped[float | None] = mapped_column(Float)
    torque_abs_mean_nm: Mapped[float | None] = mapped_column(Float)
    torque_abs_max_nm: Mapped[float | None] = mapped_column(Float)
    torque_sq_mean_nm2: Mapped[float | None] = mapped_column(Float)
    power_net_w: Mapped[float | None] = mapped_column(Float)


class FootSample(Base):
    """One foot at one step of a rollout; positions in the world frame, z up.

    ``sinkage_m`` is NULL on rigid ground (only the soft-soil contact model defines it);
    ``bottomed`` says the foot touched the rigid ground under the soil layer during the
    step (always false on rigid ground; NULL before schema 4).
    """

    __tablename__ = "foot_samples"
    __table_args__ = ({"sqlite_with_rowid": False},)

    rollout_id: Mapped[int] = mapped_column(
        ForeignKey("rollouts.id", ondelete="CASCADE"), primary_key=True
    )
    step: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    foot: Mapped[str] = mapped_column(String(32), primary_key=True)
    contact: Mapped[bool | None] = mapped_column(Boolean)
    normal_force_n: Mapped[float | None] = mapped_column(Float)
    sinkage_m: Mapped[float | None] = mapped_column(Float)
    slip_speed_m_s: Mapped[float | None] = mapped_column(Float)
    foot_x_m: Mapped[float | None] = mapped_column(Float)
    foot_y_m: Mapped[float | None] = mapped_column(Float)
    foot_z_m: Mapped[float | None] = mapped_column(Float)
    bottomed: Mapped[bool | None] = mapped_column(Boolean)


class RolloutMoments(Base):
    """Moments of the joint samples of one rollout, written with them.

    For each metric ``m`` of :data:`SAMPLE_METRICS`: ``m_n`` the number of non-NULL values,
    ``m_s`` their sum, ``m_ss`` their sum of squares, ``m_max`` their maximum (NULL when
    ``m_n`` is 0). Per-robot metrics have one value per step, the SQL ``SUM`` over the
    step's joints (NULL when every term is NULL); ``power_mech_w + power_loss_w`` is NULL
    where either is. Exactly one row per rollout that has joint samples; the definition
    in SQL and numpy is :mod:`lunarexp.db.moments`.
    """

    __table__ = Table(
        "rollout_moments",
        Base.metadata,
        Column(
            "rollout_id",
            Integer,
            ForeignKey("rollouts.id", ondelete="CASCADE"),
            primary_key=True,
            autoincrement=False,
        ),
        *(
            Column(f"{metric}_{kind}", BigInteger if kind == "n" else Float, nullable=kind != "n")
            for metric in SAMPLE_METRICS
            for kind in MOMENT_KINDS
        ),
    )


LUNAREXP_TABLES = tuple(Base.metadata.tables)
