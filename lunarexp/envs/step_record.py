"""What one control step produced, for every environment, before the automatic resets of
that step overwrite the state of the environments that ended (the env returns it in
``extras["step"]`` when ``record_steps`` is set; evaluation, replays and the viewer read
it instead of the env's attributes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lunarexp.rewards import StepSnapshot


@dataclass(frozen=True)
class StepRecord:
    """Arrays over the N environments; world frame, z up, SI units."""

    snapshot: StepSnapshot
    """What the reward terms saw (step-end torques, velocities, commands)."""
    qpos: np.ndarray
    """(N, nq) generalised positions at the end of the step."""
    base_pos_w: np.ndarray
    """(N, 3) base position, m."""
    foot_pos_w: np.ndarray
    """(N, 4, 3) foot site positions, m."""
    foot_slip_m_s: np.ndarray
    """(N, 4) horizontal foot speed at the end of the step, m/s."""
    foot_normal_force_n: np.ndarray
    """(N, 4) vertical ground force per foot, N (see the env's docstring for how it is
    averaged)."""
    foot_sinkage_m: np.ndarray | None
    """(N, 4) deepest penetration into the soil during the step, m (None on rigid ground)."""
    foot_bottomed: np.ndarray
    """(N, 4) the foot touched the rigid ground under the soil during the step."""
    joint_means: dict[str, np.ndarray] | None
    """Interval means over the step's physics substeps (``JointIntervalMeans.means()``)
    when the env measures at the physics rate, else None."""
    terminated: np.ndarray
    """(N,) the episode ended by the termination rule (fall, undesired contact)."""
    time_out: np.ndarray
    """(N,) the episode ended by its time limit or a divergence."""
    diverged: np.ndarray
    """(N,) the simulation diverged this step: its state is not physical."""
