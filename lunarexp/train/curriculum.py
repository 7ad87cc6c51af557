"""Reward and terrain curricula in the iterations of one run.

The config writes counts at the report's scale (``curriculum.reference_iterations`` =
2000); a run of ``scale.iterations`` scales each count by iterations / reference and the
difficulty rate by its inverse, so every preset goes through the same phases in the same
proportions (and paper reproduces the report's numbers exactly). Iteration k means "k
iterations completed"; the factors apply to the iteration about to run.

A soft run transferred from its rigid twin counts its iterations by
``curriculum.soft_count``: from the transfer iteration on (``continue_twin``) or from 0
(``from_zero``); every curriculum reads that count. A rigid run with
``curriculum.soil_phase_on_rigid`` has the soil phase's schedule too
(:func:`lunarexp.contact.model.trains_soil_phase`).
"""

from __future__ import annotations

from dataclasses import dataclass

from lunarexp.config import option_value
from lunarexp.contact.model import is_granular, trains_soil_phase


@dataclass(frozen=True)
class Schedule:
    total_iterations: int
    smoothing_off: int
    """Smoothing factor 0 before this iteration..."""
    smoothing_ramp: int
    """...then a linear ramp to 1 over this many."""
    terrain_start: int | None
    """First iteration on Perlin terrain; None when the terrain is flat."""
    terrain_update_every: int
    terrain_rate_per_iteration: float
    """Difficulty rise per iteration of this run."""
    transfer_iteration: int
    """Soft runs start from the rigid twin's checkpoint taken after this many iterations."""
    start_iteration: int
    """Iteration this run's count starts at: for a soft run transferred from its twin,
    transfer_iteration (continue_twin) or 0 (from_zero); 0 for every other run."""


def _scaled(n: int, factor: float) -> int:
    return int(round(n * factor))


def schedule_from_config(cfg) -> Schedule:
    """The run's :class:`Schedule`: the curriculum's report-scale counts scaled to
    ``scale.iterations`` (a soil phase's ``scale.soft_iterations`` where set; module
    docstring). Raises ValueError, naming the key, for a soil phase that would end before
    the twin's count it continues from."""
    cur = cfg.curriculum
    soft = trains_soil_phase(cfg)
    twin_total = int(cfg.scale.iterations)
    own = cfg.scale.get("soft_iterations") if soft else None
    total = twin_total if own is None else int(own)
    factor = total / float(cur.reference_iterations)
    perlin = option_value(cfg.terrain.kind) == "perlin"
    start = cur.terrain_start_soft if soft else cur.terrain_start_rigid
    # The transfer iteration is a count of the twin's, which trains scale.iterations.
    transfer = cfg.scale.transfer_iteration
    if transfer is None:
        transfer = _scaled(cur.transfer_iteration, twin_total / float(cur.reference_iterations))
    transfer = min(int(transfer), twin_total)
    if cur.get("soil_phase_on_rigid"):
        # Checked here, where training plans, not in validation: an evaluation of such a
        # policy on soil keeps the run's curriculum and must stay a valid config.
        if is_granular(cfg):
            raise ValueError(
                "curriculum.soil_phase_on_rigid: only with rigid contact (a "
                "granular run is a soil phase already)"
            )
        if total <= 0 or transfer <= 0:
            raise ValueError(
                "curriculum.soil_phase_on_rigid: the run starts from its twin's checkpoint, "
                f"so it needs a transfer iteration > 0 (got {transfer}) and iterations > 0 "
                f"(got {total})"
            )
    continues = option_value(cur.soft_count) == "continue_twin"
    start_iteration = transfer if soft and continues and total > 0 else 0
    if own is not None and start_iteration and total < start_iteration:
        raise ValueError(
            f"scale.soft_iterations = {total}: must be >= the transfer iteration "
            f"{start_iteration} with curriculum.soft_count continue_twin (the soil phase "
            "counts on from the twin's iteration)"
        )
    return Schedule(
        total_iterations=total,
        smoothing_off=_scaled(cur.smoothing_off_iterations, factor),
        smoothing_ramp=max(_scaled(cur.smoothing_ramp_iterations, factor), 1),
        terrain_start=_scaled(start, factor) if perlin else None,
        terrain_update_every=max(_scaled(cur.terrain_update_every, factor), 1),
        terrain_rate_per_iteration=(
            cur.terrain_difficulty_per_iteration / factor if factor > 0 else 0.0
        ),
        transfer_iteration=transfer,
        start_iteration=start_iteration,
    )


def reward_factor(s: Schedule, iteration: int) -> float:
    """Smoothing-group factor in [0, 1] for the iteration about to run."""
    if iteration < s.smoothing_off:
        return 0.0
    return min(1.0, (iteration - s.smoothing_off + 1) / s.smoothing_ramp)


def terrain_difficulty(s: Schedule, iteration: int, base: float = 0.0) -> float:
    """Difficulty in [0, 1]: ``base`` until the start, then rising by the rate, updated every
    ``terrain_update_every`` iterations (held between updates)."""
    if s.terrain_start is None or iteration < s.terrain_start:
        return base
    since = iteration - s.terrain_start
    since -= since % s.terrain_update_every
    return min(1.0, base + since * s.terrain_rate_per_iteration)
