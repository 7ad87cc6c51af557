"""A run's headline numbers, for the line a finished run ends on: per scenario of its home
evaluation, the traversals, falls, mean net tracking error and mean MCOT."""

from __future__ import annotations

from sqlalchemy import Engine, Integer, cast, func, select

from lunarexp.db.models import Rollout


def home_headline(engine: Engine, run_id: int) -> str:
    """``slow: 0/2 fell, net tracking error 0.993, MCOT 0.79; fast: ...`` for the run's own
    rollouts (its home evaluation), scenarios in the order they were written; empty when
    it has none."""
    query = (
        select(
            Rollout.scenario,
            func.count(),
            func.sum(cast(Rollout.fell, Integer)),
            func.avg(Rollout.net_tracking_error),
            func.avg(Rollout.mcot),
            func.min(Rollout.id),
        )
        .where(Rollout.run_id == run_id)
        .group_by(Rollout.scenario)
        .order_by(func.min(Rollout.id))
    )
    with engine.connect() as conn:
        rows = conn.execute(query).all()
    parts = []
    for scenario, n, fell, tracking, mcot, _ in rows:
        numbers = [f"{int(fell or 0)}/{n} fell"]
        if tracking is not None:
            numbers.append(f"net tracking error {tracking:.3f}")
        if mcot is not None:
            numbers.append(f"MCOT {mcot:.2f}")
        parts.append(f"{scenario}: {', '.join(numbers)}")
    return "; ".join(parts)
