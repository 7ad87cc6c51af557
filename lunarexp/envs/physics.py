"""The simulation under the environment: N robots on one terrain in a ``mujoco.batch.Batch``.

One control step holds the PD targets for ``physics_hz / control_hz`` physics substeps.
Rigid contact: the substeps run in one Batch call, in C. RFT contact: each substep first
computes the granular wrench on every foot from the current state and writes it to
``xfrc_applied``, then advances one substep. With ``measure_physics_rate`` (evaluation)
both read joint torque and velocity after each substep (``joint_interval``): rigid still in
one C call (``Batch.rollout`` recording each substep), RFT in its substep loop; rewards
always see the step-end values. ``foot_normal_force_n`` is the vertical ground force of each
foot averaged over the control step's substeps (rigid: when measuring; otherwise the touch
sensor at the step's end).

:class:`BatchPhysics` is the contact models' view of the simulation
(:class:`lunarexp.contact.model.PhysicsView`): foot states, the ground under a point, foot
wrenches and substeps. The environment (lunarexp.envs.quadruped_env) builds on it.
"""

from __future__ import annotations

import mujoco
import mujoco.batch
import numpy as np

from lunarexp.analysis.power import JointIntervalMeans
from lunarexp.envs.divergence import INSTABILITY_WARNINGS, warning_counts
from lunarexp.envs.observations import NUM_ACTIONS
from lunarexp.robot.model import build_model
from lunarexp.terrain import Terrain


class BatchPhysics:
    """The compiled model, its batch of ``num_envs`` simulations and their bound arrays
    (``qpos``, ``qvel``, ``ctrl``, ``xfrc``, ``sensordata``, ``site_xpos``, ...), and the
    foot contact quantities of the last control step."""

    def __init__(
        self,
        cfg,
        num_envs: int,
        rng: np.random.Generator,
        terrain: Terrain,
        difficulty: float,
        contact,
    ) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        self.rng = rng
        self.terrain = terrain
        self.difficulty = difficulty
        self.contact = contact
        self.substeps = int(round(float(cfg.contact.physics_hz) / float(cfg.env.control_hz)))
        self.model, self.info = self._build_model()
        n = num_envs
        self.foot_normal_force_n = np.zeros((n, 4))
        self.foot_sinkage_m: np.ndarray | None = None  # (N, 4) with a soil layer
        # Evaluation sets measure_physics_rate: joint torque and power are then accumulated
        # at every physics substep into joint_interval, for both contact models alike.
        # Training leaves it off: rigid steps in one C call, and the power reward reads
        # the step-end torque (control rate).
        self.measure_physics_rate = False
        self.joint_interval = JointIntervalMeans((n, NUM_ACTIONS))
        # Per foot: touched the rigid ground under the soil during the last step (soft).
        self.foot_bottomed = np.zeros((n, 4), bool)
        # Which simulations a MuJoCo warning stopped inside advance_measured this step.
        self._warning_stop = np.zeros(n, bool)
        self._make_batch()

    def _make_batch(self, state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        threads = int(self.cfg.runtime.sim_threads)
        self.batch = mujoco.batch.Batch(self.model, self.num_envs, threads, persistent=True)
        self.qpos = self.batch.bind("qpos")
        self.qvel = self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.xfrc = self.batch.bind("xfrc_applied")
        self.sensordata = self.batch.bind("sensordata")
        self.site_xpos = self.batch.bind("site_xpos")
        self.site_xmat = self.batch.bind("site_xmat")
        self.geom_xpos = self.batch.bind("geom_xpos")
        self.geom_xmat = self.batch.bind("geom_xmat")
        self.actuator_force = self.batch.bind("actuator_force")
        self._rollout_out: dict[int, dict[str, np.ndarray]] = {}  # advance_measured's buffers
        self._warnings_seen = warning_counts(self.batch, INSTABILITY_WARNINGS)
        if not hasattr(self, "friction"):
            self.friction = self.contact.initial_friction(self.rng)
        self._apply_friction()
        if state is not None:
            qpos, qvel, ctrl = state
            self.qpos[:] = qpos
            self.qvel[:] = qvel
            self.ctrl[:] = ctrl
            self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)

    def _apply_friction(self) -> None:
        # MuJoCo takes the larger coefficient of a geom pair: the one that carries the value
        # (feet in rigid, the ground under the soil in soft) gets it, the other side 0.
        fr = self.batch.expand("geom_friction")
        carrier, other = self.contact.friction_geoms(self.info)
        fr[:, carrier, 0] = self.friction[:, None]
        fr[:, other, 0] = 0.0

    def set_friction(self, friction) -> None:
        """Give the environments the sliding friction ``friction`` (scalar or (N,)): of the
        feet on rigid ground, of the ground under the soil in soft. Kept across rebuilds."""
        self.friction = np.broadcast_to(np.asarray(friction, dtype=float), (self.num_envs,)).copy()
        self._apply_friction()

    def set_start_poses(self, xy_m: np.ndarray, yaw_rad: np.ndarray) -> None:
        """Fix every environment's reset pose from now on: base at world (x, y) ``xy_m``
        (N, 2), m, heading ``yaw_rad`` (N,) about world z (0 = base x along world x), standing
        on the surface there. Takes effect at the next reset (call ``reset()``)."""
        self.start_xy_m = np.array(xy_m, dtype=float).reshape(self.num_envs, 2)
        self.start_yaw_rad = np.array(yaw_rad, dtype=float).reshape(self.num_envs)

    def _build_model(self):
        cfg = self.cfg
        return build_model(
            cfg.robot,
            cfg.contact.physics_hz,
            cfg.env.gravity_m_s2,
            lambda spec: self.terrain.add_to_spec(spec, self.difficulty),
            foot_visual_mesh=self.contact.foot_visual_mesh,
            physics=cfg.physics,
        )

    def set_terrain_difficulty(self, difficulty: float) -> None:
        """Regenerate the heightfield at a new difficulty (keeps every env's state).

        The model is compiled afresh and the batch rebuilt around it: patching a compiled
        model's hfield data leaves MuJoCo's derived collision data (the hfield geom's size,
        the world's bounding-volume hierarchy) at the old heights, and feet sank up to 2 cm
        into a 0.2 heightfield made from a flat one.
        """
        difficulty = float(np.clip(difficulty, 0.0, 1.0))
        if difficulty == self.difficulty or self.terrain.kind != "perlin":
            self.difficulty = difficulty
            return
        self.difficulty = difficulty
        state = (self.qpos.copy(), self.qvel.copy(), self.ctrl.copy())
        self.model, self.info = self._build_model()
        self._make_batch(state)

    # ------------------------------------------------------------------ the PhysicsView
    def foot_state(self):
        sd = self.sensordata
        pos = self.site_xpos[:, self.info.foot_sites]
        rot = self.site_xmat[:, self.info.foot_sites].reshape(self.num_envs, 4, 3, 3)
        linvel = sd[:, self.info.sensor_foot_linvel]
        angvel = sd[:, self.info.sensor_foot_angvel]
        return pos, rot, linvel, angvel

    def ground_under(self, xy: np.ndarray):
        return self.terrain.height_and_normal(xy[..., 0], xy[..., 1], self.difficulty)

    def apply_foot_wrench(self, wrench: np.ndarray) -> None:
        self.xfrc[:, self.info.foot_bodies] = wrench

    def substep(self) -> None:
        """One physics substep; with ``measure_physics_rate``, add it to ``joint_interval``
        (torque applied during it, joint velocity after it)."""
        self.batch.step(nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
        if self.measure_physics_rate:
            self.joint_interval.add(self.actuator_force, self.qvel[:, self.info.qvel_joints])

    def advance(self, substeps: int) -> None:
        self.batch.step(nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)

    def advance_measured(self, substeps: int) -> np.ndarray:
        """Advance ``substeps`` substeps in one C call (``Batch.rollout``, recording after
        each), add each to ``joint_interval`` as :meth:`substep` does, and return the foot
        touch forces of every substep, (N, substeps, 4), N.

        The states and readings are bit-identical to a loop of :meth:`substep` (the stages
        :meth:`substep` computes after the last one are computed here too), without a
        thread-pool round trip per substep. A simulation whose MuJoCo warning counters rise
        stops stepping inside the call, so any warning (not only the instabilities
        :meth:`_diverged` watches) ends its episode as diverged.
        """
        out = self._rollout_out.get(substeps)
        before = warning_counts(self.batch)
        out = self._rollout_out[substeps] = self.batch.rollout(
            substeps, record=("actuator_force", "qvel", "sensordata"), out=out
        )
        self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._warning_stop = warning_counts(self.batch) > before
        self.joint_interval.add_series(
            out["actuator_force"], out["qvel"][:, :, self.info.qvel_joints]
        )
        return out["sensordata"][:, :, self.info.sensor_foot_touch]

    def foot_touch_n(self) -> np.ndarray:
        return self.sensordata[:, self.info.sensor_foot_touch]

    def _physics_step(self) -> None:
        """One control step of physics, by the contact model. With ``measure_physics_rate``
        the joint readings are taken after every substep; the trajectory is the same either
        way (a loop of single substeps and one call of many give bit-identical states)."""
        if self.measure_physics_rate:
            self.joint_interval.reset()
        self._warning_stop[:] = False
        out = self.contact.step(self, self.substeps, self.measure_physics_rate)
        self.foot_normal_force_n = out.foot_normal_force_n
        self.foot_sinkage_m = out.foot_sinkage_m
        self.foot_bottomed = out.foot_bottomed
