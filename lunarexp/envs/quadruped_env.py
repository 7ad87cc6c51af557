"""Batched locomotion environment (rsl-rl-lib 5.x VecEnv) over ``mujoco.batch.Batch``.

One control step (``env.control_hz``, 50 Hz) holds the PD targets q* = action_scale x a +
q_default for ``physics_hz / control_hz`` physics substeps of the simulation under it
(lunarexp.envs.physics: how rigid and RFT contact step, what evaluation measures). The
observations are built by lunarexp.envs.observations (the report's table).

Termination: a base, thigh or shank geom touching the surface the robot stands on (the
terrain, or the soil surface ``soil_offset_m`` above it in soft), or a fall (tilt beyond
``env.fall_tilt_rad``, base centre below ``env.fall_height_m`` above that surface): one rule
for both contact models (lunarexp.envs.termination).

Resets place each robot at its tile centre with a random heading, or at the pose
``set_start_poses`` gave (evaluation). Divergence (lunarexp.envs.divergence) resets that
environment: not a termination the policy is blamed for; it is logged under
``/divergence/resets`` and flagged as a time-out.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from lunarexp.contact.model import make_contact, trains_soil_phase
from lunarexp.envs.commands import Commands
from lunarexp.envs.divergence import INSTABILITY_WARNINGS, unphysical, warning_counts
from lunarexp.envs.gait_clock import GaitClock
from lunarexp.envs.observations import HISTORY, NUM_ACTIONS, observations
from lunarexp.envs.physics import BatchPhysics
from lunarexp.envs.step_record import StepRecord
from lunarexp.envs.termination import surface_gaps_m, surface_probes
from lunarexp.rewards import RewardManager, StepSnapshot, gait_clock_params
from lunarexp.robot.frames import rotmat_from_quat_wxyz
from lunarexp.terrain import Terrain

TERRAIN_TILES = 4
"""Perlin terrain is a TERRAIN_TILES x TERRAIN_TILES grid; tile rows scale the amplitude."""


class QuadrupedEnv(BatchPhysics, VecEnv):
    """N parallel quadrupeds on one terrain with rigid or RFT foot contact."""

    def __init__(
        self,
        cfg,
        num_envs: int | None = None,
        seed: int | None = None,
        terrain_difficulty: float | None = None,
        device: str = "cpu",
    ):
        self.cfg = cfg
        self.device = device
        num_envs = int(num_envs if num_envs is not None else cfg.scale.num_envs)
        self.num_actions = NUM_ACTIONS
        self.seed = int(cfg.seed if seed is None else seed)

        self.control_dt = 1.0 / float(cfg.env.control_hz)
        self.max_episode_length = int(round(cfg.env.episode_s / self.control_dt))
        self.resample_steps = int(round(cfg.env.command_resample_s / self.control_dt))

        terrain = Terrain.from_config(
            cfg.terrain, seed=self.seed, rows=TERRAIN_TILES, cols=TERRAIN_TILES
        )
        difficulty = float(
            cfg.terrain.difficulty if terrain_difficulty is None else terrain_difficulty
        )
        rng = np.random.default_rng(self.seed)
        contact = make_contact(cfg, num_envs)
        BatchPhysics.__init__(self, cfg, num_envs, rng, terrain, difficulty, contact)
        self.total_mass_kg = self.info.total_mass_kg
        self.rewards = RewardManager(cfg.reward, self.control_dt)
        self.gait_clock = GaitClock(*gait_clock_params(cfg.reward), self.num_envs)
        self.soil_offset_m = self.contact.soil_offset_m

        n = self.num_envs
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        speed_draw = not cfg.env.cmd_speed_soil_only or trains_soil_phase(cfg)
        self.command = Commands(cfg.env, n, self.control_dt, speed_draw=speed_draw)
        self.commands = self.command.value  # in force (ramped), updated in place
        self.actions = np.zeros((n, 12))
        self.last_actions = np.zeros((n, 12))
        self.angvel_hist = np.zeros((n, HISTORY, 3))
        self.prev_qdot = np.zeros((n, 12))
        self.prev_foot_contact = np.zeros((n, 4), bool)
        self.foot_air_time_s = np.zeros((n, 4))
        self.prev_foot_vel = np.zeros((n, 4, 3))
        self.start_xy_m: np.ndarray | None = None  # set_start_poses: fixed reset poses
        self.start_yaw_rad: np.ndarray | None = None
        ug = self.info.undesired_geoms
        self.undesired_probes = surface_probes(self.model.geom_type[ug], self.model.geom_size[ug])
        self.divergence_resets = 0
        self.record_steps = False
        """Return a StepRecord in ``extras["step"]`` (evaluation, replay, viewer)."""
        self.reset_idx(np.arange(n))
        self._compute_state()

    # ------------------------------------------------------------------ state and observations
    def _compute_state(self) -> None:
        qpos, qvel = self.qpos, self.qvel
        self.base_pos_w = qpos[:, :3].copy()
        self.base_rot = rotmat_from_quat_wxyz(qpos[:, 3:7])
        lin_w = qvel[:, :3]
        self.base_linvel_w = lin_w.copy()
        self.base_linvel_b = np.einsum("nji,nj->ni", self.base_rot, lin_w)
        self.base_angvel_b = qvel[:, 3:6].copy()  # free joint: angular velocity in the body frame
        self.projected_gravity_b = -self.base_rot[:, 2, :]  # R^T (0, 0, -1)
        self.q = qpos[:, self.info.qpos_joints].copy()
        self.qdot = qvel[:, self.info.qvel_joints].copy()

    def _observations(self) -> TensorDict:
        return observations(
            angvel_hist=self.angvel_hist,
            base_angvel_b=self.base_angvel_b,
            projected_gravity_b=self.projected_gravity_b,
            command=self.commands,
            q=self.q,
            qdot=self.qdot,
            action=self.actions,
            base_linvel_b=self.base_linvel_b,
            clock=self.gait_clock.observations(),
            policy_sees_base_linvel=bool(self.cfg.env.policy_sees_base_linvel),
        )

    def get_observations(self) -> TensorDict:
        return self._observations()

    # ------------------------------------------------------------------ episodes
    def resample_commands(self, env_ids: np.ndarray) -> None:
        self.command.resample(env_ids, self.episode_length_buf.numpy(), self.rng)

    def set_commands(self, commands: np.ndarray) -> None:
        """Fix the (N, 3) base-frame targets (evaluation), ramped in after each reset."""
        self.command.fix(commands, self.episode_length_buf.numpy())

    def spawn_pose(self, env_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base positions (n, 3) and yaw angles (n,) for resets: the start poses if set
        (``set_start_poses``), else tile centres with headings drawn uniformly."""
        if self.start_xy_m is not None:
            xy = self.start_xy_m[env_ids]
        else:
            xy = self.terrain.spawn_xy(env_ids)
        z, _ = self.ground_under(xy)
        pos = np.column_stack([xy, z + self.info.stand_height_m + self.soil_offset_m + 0.005])
        if self.start_yaw_rad is not None:
            yaw = self.start_yaw_rad[env_ids]
        else:
            yaw = self.rng.uniform(-math.pi, math.pi, len(env_ids))
        return pos, yaw

    def reset_idx(self, env_ids: np.ndarray) -> None:
        env_ids = np.asarray(env_ids, dtype=np.int64)
        if len(env_ids) == 0:
            return
        self.batch.reset(env_ids, keyframe=0, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._warnings_seen[env_ids] = warning_counts(self.batch, INSTABILITY_WARNINGS)[env_ids]
        pos, yaw = self.spawn_pose(env_ids)
        self.qpos[env_ids, :3] = pos
        zero = np.zeros_like(yaw)  # quaternion (w, x, y, z) of the heading about world z
        self.qpos[env_ids, 3:7] = np.column_stack([np.cos(yaw / 2), zero, zero, np.sin(yaw / 2)])
        self.qvel[env_ids] = 0.0
        self.ctrl[env_ids] = self.info.default_q
        self.xfrc[env_ids] = 0.0
        self.contact.reset(env_ids, self.rng)
        self.batch.forward(env_ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self.episode_length_buf[torch.as_tensor(env_ids)] = 0
        for history in (
            self.actions,
            self.last_actions,
            self.angvel_hist,
            self.prev_qdot,
            self.foot_air_time_s,
            self.prev_foot_vel,
            self.gait_clock.phase,
        ):
            history[env_ids] = 0.0
        self.prev_foot_contact[env_ids] = True
        self.resample_commands(env_ids)

    def reset(self) -> tuple[TensorDict, dict]:
        self.reset_idx(np.arange(self.num_envs))
        self._compute_state()
        return self._observations(), {}

    # ------------------------------------------------------------------ step
    def step(self, actions: torch.Tensor):
        a = actions.detach().cpu().numpy().astype(np.float64)
        a = np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
        self.last_actions[:] = self.actions
        self.actions[:] = a
        # The policy sees omega(t - 7 dt) .. omega(t - dt) (report): push the pre-step value.
        self.angvel_hist = np.roll(self.angvel_hist, -1, axis=1)
        self.angvel_hist[:, -1] = self.base_angvel_b
        self.ctrl[:] = self.cfg.env.action_scale * a + self.info.default_q
        self._physics_step()
        self._compute_state()

        self.episode_length_buf += 1
        if self.command.ramp_steps:
            self.command.ramp(np.arange(self.num_envs), self.episode_length_buf.numpy())
        diverged = self._diverged()
        foot_contact = self.foot_normal_force_n > float(self.cfg.contact.contact_force_threshold_n)
        touchdown = self._update_air_time(foot_contact)
        undesired = (self.undesired_gaps_m() <= 0.0).sum(axis=1)
        snap = self._snapshot(undesired, touchdown)
        reward, parts = self.rewards.compute(snap)
        self.last_snapshot = snap

        terminated = ((undesired > 0) | self._fell()) & ~diverged
        time_out = (self.episode_length_buf.numpy() >= self.max_episode_length) | diverged
        reward = np.where(diverged, 0.0, reward)
        done = terminated | time_out

        _, _, foot_linvel, _ = self.foot_state()
        self.prev_foot_vel = foot_linvel.copy()
        self.prev_foot_contact = foot_contact
        self.prev_qdot = self.qdot.copy()

        steps = self.episode_length_buf.numpy()
        self.resample_commands(np.nonzero((steps % self.resample_steps == 0) & ~done)[0])

        extras = self._extras(parts, terminated, time_out, diverged)
        if self.record_steps:  # before the automatic resets below overwrite the state
            extras["step"] = self._step_record(snap, foot_linvel, terminated, time_out, diverged)
        done_ids = np.nonzero(done)[0]
        if len(done_ids):
            self.reset_idx(done_ids)
            self._compute_state()
            self.angvel_hist[done_ids] = 0.0
        obs = self._observations()
        return (
            obs,
            torch.as_tensor(reward, dtype=torch.float32),
            torch.as_tensor(done, dtype=torch.long),
            extras,
        )

    def _update_air_time(self, foot_contact: np.ndarray) -> np.ndarray:
        """Advance each foot's air time (s off the ground, up to and including this step)
        from its (N, 4) contact; returns the touchdowns (in contact now, not before)."""
        touchdown = foot_contact & ~self.prev_foot_contact
        self.foot_air_time_s = np.where(self.prev_foot_contact, 0.0, self.foot_air_time_s)
        self.foot_air_time_s += np.where(foot_contact & ~touchdown, 0.0, self.control_dt)
        return touchdown

    def _snapshot(self, undesired: np.ndarray, touchdown: np.ndarray) -> StepSnapshot:
        """What the reward terms see of this step (copies of what the next step changes)."""
        return StepSnapshot(
            cmd=self.commands.copy(),
            base_linvel_b=self.base_linvel_b,
            base_angvel_b=self.base_angvel_b,
            projected_gravity_b=self.projected_gravity_b,
            q=self.q,
            qdot=self.qdot,
            qddot=(self.qdot - self.prev_qdot) / self.control_dt,
            torque_nm=self.actuator_force.copy(),
            action=self.actions.copy(),
            last_action=self.last_actions.copy(),
            q_min=self.info.q_min,
            q_max=self.info.q_max,
            undesired_contacts=undesired,
            foot_touchdown=touchdown,
            **self.gait_clock.tick(self),
            foot_vel_w=self.prev_foot_vel,
            foot_air_time_s=self.foot_air_time_s.copy(),
        )

    def _extras(self, parts, terminated, time_out, diverged) -> dict:
        """rsl-rl's extras: time-outs for bootstrapping, and the per-step log means."""
        self.divergence_resets += int(diverged.sum())
        log = {f"/reward/{k}": float(v.mean()) for k, v in parts.items()}
        log["/divergence/resets"] = float(diverged.sum())
        log["/episode/terminations"] = float(terminated.sum())
        # diverged: which envs diverged this step (they are reset and flagged as time-outs).
        return {
            "time_outs": torch.as_tensor(time_out),
            "diverged": torch.as_tensor(diverged),
            "log": log,
        }

    def _step_record(self, snap, foot_linvel, terminated, time_out, diverged) -> StepRecord:
        sinkage = self.foot_sinkage_m
        return StepRecord(
            snapshot=snap,
            qpos=self.qpos.copy(),
            base_pos_w=self.base_pos_w.copy(),
            foot_pos_w=self.foot_positions_w(),
            foot_slip_m_s=np.linalg.norm(foot_linvel[..., :2], axis=-1),
            foot_normal_force_n=self.foot_normal_force_n.copy(),
            foot_sinkage_m=None if sinkage is None else sinkage.copy(),
            foot_bottomed=self.foot_bottomed.copy(),
            joint_means=self.joint_interval.means() if self.measure_physics_rate else None,
            terminated=terminated,
            time_out=time_out,
            diverged=diverged,
        )

    def _diverged(self) -> np.ndarray:
        """(N,) simulations that diverged this step (lunarexp.envs.divergence)."""
        warnings = warning_counts(self.batch, INSTABILITY_WARNINGS)
        bad = unphysical(
            self.qpos, self.qvel, self.batch.status, self.base_linvel_w, self.qdot, self.cfg.env
        )
        bad |= self._warning_stop | (warnings > self._warnings_seen)
        self._warnings_seen = warnings
        return bad

    def _fell(self) -> np.ndarray:
        upright_cos = -self.projected_gravity_b[:, 2]
        tilted = upright_cos < math.cos(float(self.cfg.env.fall_tilt_rad))
        ground_z, _ = self.ground_under(self.base_pos_w[:, :2])
        surface_z = ground_z + self.soil_offset_m
        low = self.base_pos_w[:, 2] - surface_z < float(self.cfg.env.fall_height_m)
        return tilted | low

    def undesired_gaps_m(self) -> np.ndarray:
        """(N, len(UNDESIRED_CONTACT_BODIES)) distance (m) of the base, thigh and shank geoms
        to the surface the robot stands on (terrain, or soil surface in soft); <= 0: touch."""
        ug = self.info.undesired_geoms
        return surface_gaps_m(
            self.undesired_probes,
            self.geom_xpos[:, ug],
            self.geom_xmat[:, ug],
            self.ground_under,
            self.soil_offset_m,
        )

    # ------------------------------------------------------------------ helpers for analysis
    def foot_positions_w(self) -> np.ndarray:
        return self.site_xpos[:, self.info.foot_sites].copy()
