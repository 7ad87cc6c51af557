"""Per-rollout moments of the joint samples (table ``rollout_moments``), in SQL and numpy.

Both definitions give, for each metric of :data:`SAMPLE_METRICS`, the count, sum, sum of
squares and maximum of its non-NULL values (see :class:`RolloutMoments`). A NaN sample
is NULL here as in the database (``writes`` stores NaN as NULL). The numpy form runs
when a rollout is written, the SQL form migrates older databases and covers a rollout
whose row is missing; tests pin that they agree.

``abs_torque`` describes |tau| over the physics substeps where the samples carry the
interval means (``power_sampling = physics``): its sum adds ``torque_abs_mean_nm``, its sum
of squares ``torque_sq_mean_nm2`` and its max takes ``torque_abs_max_nm``, so the mean, the
sd (from E[tau^2] - E[|tau|]^2) and the peak are those of the substep series, each control
step standing for its substeps. A row without them (step-end rows written before schema
4) falls back to its step-end |torque_nm|.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lunarexp.db.models import MOMENT_KINDS, SAMPLE_METRICS

MOMENT_COLUMNS: tuple[str, ...] = tuple(
    f"{metric}_{kind}" for metric in SAMPLE_METRICS for kind in MOMENT_KINDS
)
"""The moment columns of ``rollout_moments`` (all but ``rollout_id``), in table order."""


def moments_sql(expr: str, prefix: str) -> str:
    """SQL select items ``prefix_n, prefix_s, prefix_ss, prefix_max`` of ``expr``."""
    return (
        f"CAST(COUNT({expr}) AS BIGINT) AS {prefix}_n, SUM({expr}) AS {prefix}_s, "
        f"SUM(({expr}) * ({expr})) AS {prefix}_ss, MAX({expr}) AS {prefix}_max"
    )


def rollout_moments_sql(rollout_ids: str, physics_columns: bool = True) -> str:
    """A SELECT of ``rollout_id`` and :data:`MOMENT_COLUMNS` from ``joint_samples``, one row
    per rollout in the subquery ``rollout_ids`` that has samples.

    The inner query groups by (rollout, step), the order of the table's primary key, so
    neither backend needs to sort; per-joint moments pass through the step level as
    partial sums. ``physics_columns=False`` reads the step-end ``torque_nm`` only, for
    databases older than schema 4 (which lack the physics-rate columns; for their rows
    both forms give the same numbers).
    """
    if physics_columns:
        abs_mean = "COALESCE(js.torque_abs_mean_nm, ABS(js.torque_nm))"
        sq_mean = "COALESCE(js.torque_sq_mean_nm2, js.torque_nm * js.torque_nm)"
        abs_max = "COALESCE(js.torque_abs_max_nm, ABS(js.torque_nm))"
    else:
        abs_mean, sq_mean, abs_max = (
            "ABS(js.torque_nm)",
            "js.torque_nm * js.torque_nm",
            "ABS(js.torque_nm)",
        )
    return f"""
        SELECT rollout_id,
               CAST(SUM(tau_n) AS BIGINT) AS abs_torque_n, SUM(tau_s) AS abs_torque_s,
               SUM(tau_ss) AS abs_torque_ss, MAX(tau_max) AS abs_torque_max,
               {moments_sql("mech_w", "mech_power")},
               CAST(SUM(loss_n) AS BIGINT) AS power_loss_n, SUM(loss_s) AS power_loss_s,
               SUM(loss_ss) AS power_loss_ss, MAX(loss_max) AS power_loss_max,
               {moments_sql("total_w", "total_power")}
        FROM (
            SELECT js.rollout_id, js.step,
                   SUM(js.power_mech_w) AS mech_w,
                   SUM(js.power_mech_w + js.power_loss_w) AS total_w,
                   COUNT({abs_mean}) AS tau_n, SUM({abs_mean}) AS tau_s,
                   SUM({sq_mean}) AS tau_ss, MAX({abs_max}) AS tau_max,
                   COUNT(js.power_loss_w) AS loss_n, SUM(js.power_loss_w) AS loss_s,
                   SUM(js.power_loss_w * js.power_loss_w) AS loss_ss,
                   MAX(js.power_loss_w) AS loss_max
            FROM joint_samples js
            WHERE js.rollout_id IN ({rollout_ids})
            GROUP BY js.rollout_id, js.step
        ) per_step
        GROUP BY rollout_id
    """


def sample_moments(joint_samples: Mapping[str, np.ndarray]) -> dict[str, int | float | None] | None:
    """:data:`MOMENT_COLUMNS` of one rollout's joint sample arrays (as ``store_rollout``
    takes them, already checked), as Python scalars; None when there are no samples.

    A missing or None float column counts as all NULL, as ``store_rollout`` stores it.
    """
    step = np.asarray(joint_samples["step"])
    if step.size == 0:
        return None

    def column(name: str) -> np.ndarray:
        values = joint_samples.get(name)
        if values is None:
            return np.full(step.shape, np.nan)
        return np.asarray(values, dtype=np.float64)

    torque, mech, loss = column("torque_nm"), column("power_mech_w"), column("power_loss_w")
    abs_mean = _coalesce(column("torque_abs_mean_nm"), np.abs(torque))
    sq_mean = _coalesce(column("torque_sq_mean_nm2"), torque * torque)
    abs_max = _coalesce(column("torque_abs_max_nm"), np.abs(torque))
    steps, step_of_row = np.unique(step, return_inverse=True)

    def per_step_sum(values: np.ndarray) -> np.ndarray:
        # SQL SUM over a step's rows: NULLs skipped, NULL when all are.
        valid = ~np.isnan(values)
        sums = np.bincount(step_of_row[valid], weights=values[valid], minlength=steps.size)
        counts = np.bincount(step_of_row[valid], minlength=steps.size)
        return np.where(counts > 0, sums, np.nan)

    return {
        **_moments(abs_mean, "abs_torque", squares=sq_mean, peaks=abs_max),
        **_moments(per_step_sum(mech), "mech_power"),
        **_moments(loss, "power_loss"),
        **_moments(per_step_sum(mech + loss), "total_power"),
    }


def _coalesce(values: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """SQL COALESCE: ``values`` where not NULL (NaN), else ``fallback``."""
    return np.where(np.isnan(values), fallback, values)


def _moments(
    values: np.ndarray,
    prefix: str,
    squares: np.ndarray | None = None,
    peaks: np.ndarray | None = None,
) -> dict[str, int | float | None]:
    """Count, sum, sum of squares and max of the non-NULL ``values``, as SQL's COUNT, SUM
    and MAX; ``squares`` and ``peaks``, when given, stand for the squares and for the
    values in the last two (their own NULLs skipped, as SQL does)."""
    valid = values[~np.isnan(values)]
    if valid.size == 0:
        return {f"{prefix}_n": 0, f"{prefix}_s": None, f"{prefix}_ss": None, f"{prefix}_max": None}
    # Not np.dot: BLAS threads spinning after the call slow the sample INSERT that
    # follows by ~10 % on a busy machine.
    squares = np.square(valid) if squares is None else squares[~np.isnan(squares)]
    peaks = valid if peaks is None else peaks[~np.isnan(peaks)]
    return {
        f"{prefix}_n": int(valid.size),
        f"{prefix}_s": float(valid.sum()),
        f"{prefix}_ss": float(squares.sum()) if squares.size else None,
        f"{prefix}_max": float(peaks.max()) if peaks.size else None,
    }
