"""Replay of a stored evaluation traversal from its run's checkpoint, seed and command.

States are not stored, so a traversal is simulated again exactly as
``lunarexp.evaluate.traversals.run_scenario`` produced it: the run's evaluation config,
all ``scale.eval_traversals`` traversals of the scenario as one batch seeded by the
rollout's ``eval_seed`` (spawn poses, friction, soil and commands come from that seed's
draws over the whole batch), the deterministic actor of the latest checkpoint. The
traversal is environment ``index`` of that batch. Replaying the whole batch costs
``eval_traversals`` times a single traversal, and is the only way that does not
re-derive the environment's random draws by hand.

Fidelity: the replayed joint torques and speeds must equal the stored ``joint_samples``
(the simulation is deterministic, so they agree to the bit when code and config are those
of the run); :class:`ReplayMismatch` says by how much they do not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sqlalchemy import select

from lunarexp.analysis.gait import StanceRule, stance_from_force
from lunarexp.analysis.power import DT50M, motor_power
from lunarexp.db import JointSample, Rollout
from lunarexp.db.evaluations import home_rollout
from lunarexp.evaluate.driver import drive, setup_scenario
from lunarexp.robot.model import JOINT_NAMES
from lunarexp.stored_run import StoredRun, load_actor, load_run
from lunarexp.train.trainer import set_threads

DEFAULT_ATOL = 1e-6
"""Largest accepted |replayed - stored| for torque (N m) and joint speed (rad/s)."""


class ReplayMismatch(RuntimeError):
    """The replayed traversal is not the stored one."""


@dataclass
class Replay:
    """One replayed traversal, sampled after each control step (T steps)."""

    run: StoredRun
    scenario: str
    index: int
    eval_seed: int
    command: np.ndarray  # (3,) vx, vy (m/s), yaw rate (rad/s), base frame
    dt_s: float
    qpos: np.ndarray  # (T, nq) state after each step, before any automatic reset
    torque_nm: np.ndarray  # (T, 12) joints in JOINT_NAMES order
    qdot_rad_s: np.ndarray  # (T, 12)
    base_linvel_b: np.ndarray  # (T, 3) base frame
    yaw_rate_rad_s: np.ndarray  # (T,) base angular velocity about base z
    foot_contact: np.ndarray  # (T, 4) bool, feet in FOOT_NAMES order
    power_total_w: np.ndarray  # (T,) the robot's electrical power (12 drives)
    fell: bool
    max_dev_torque_nm: float
    max_dev_qdot_rad_s: float
    model: object  # MjModel of the evaluation terrain
    soil_offset_m: float | None  # soil surface above the rigid terrain (soft contact)

    @property
    def steps(self) -> int:
        return int(self.torque_nm.shape[0])


@dataclass(frozen=True)
class StoredRollout:
    id: int
    scenario: str
    index: int
    eval_seed: int
    command: np.ndarray  # (3,)
    dt_s: float
    steps: int
    fell: bool
    torque_nm: np.ndarray  # (T, 12)
    qdot_rad_s: np.ndarray  # (T, 12)


def stored_rollout(engine, run_id: int, scenario: str, index: int) -> StoredRollout:
    """A rollout row and its joint samples as (T, 12) arrays; LookupError if absent."""
    with engine.connect() as conn:
        # The run's own rollout: a replay re-runs it under the run's config.
        row = conn.execute(
            select(Rollout).where(
                Rollout.run_id == int(run_id),
                Rollout.scenario == scenario,
                Rollout.traversal_index == int(index),
                home_rollout(),
            )
        ).first()
        if row is None:
            have = conn.execute(
                select(Rollout.scenario, Rollout.traversal_index)
                .where(Rollout.run_id == int(run_id))
                .order_by(Rollout.scenario, Rollout.traversal_index)
            ).all()
            listed = ", ".join(f"{s}/{i}" for s, i in have) or "none"
            raise LookupError(
                f"run {run_id} has no rollout {scenario}/{index} (stored scenario/index: {listed})"
            )
        samples = conn.execute(
            select(
                JointSample.step, JointSample.joint, JointSample.torque_nm, JointSample.qdot_rad_s
            ).where(JointSample.rollout_id == row.id)
        ).all()
    steps = int(round(row.duration_s / row.dt_s))
    column = {name: j for j, name in enumerate(JOINT_NAMES)}
    tau = np.full((steps, 12), np.nan)
    qd = np.full((steps, 12), np.nan)
    for step, joint, torque, qdot in samples:
        tau[step, column[joint]] = torque
        qd[step, column[joint]] = qdot
    if np.isnan(tau).any() or np.isnan(qd).any():
        raise ReplayMismatch(
            f"rollout {row.id} lacks joint samples for some of its {steps} steps x 12 joints"
        )
    command = np.array([row.cmd_vx_m_s, row.cmd_vy_m_s, row.cmd_yaw_rate_rad_s])
    return StoredRollout(
        id=row.id,
        scenario=row.scenario,
        index=int(index),
        eval_seed=int(row.eval_seed),
        command=command,
        dt_s=float(row.dt_s),
        steps=steps,
        fell=bool(row.fell),
        torque_nm=tau,
        qdot_rad_s=qd,
    )


def replay_rollout(
    engine,
    run_id: int,
    scenario: str = "slow",
    index: int = 0,
    *,
    max_steps: int | None = None,
    atol: float = DEFAULT_ATOL,
    check: bool = True,
) -> Replay:
    """Simulate stored traversal ``scenario``/``index`` of run ``run_id`` again.

    ``max_steps`` replays only the first steps (the prefix of a deterministic rollout is
    exact). Raises ReplayMismatch when ``check`` and the replay leaves the stored samples
    by more than ``atol`` or the command differs.
    """
    run = load_run(engine, run_id)
    stored = stored_rollout(engine, run_id, scenario, index)
    cfg = run.cfg
    scenarios = {str(s.name): s for s in cfg.eval.scenarios}
    if scenario not in scenarios:
        raise LookupError(
            f"run {run_id}'s config has no scenario {scenario!r} (has {sorted(scenarios)})"
        )
    n = int(cfg.scale.eval_traversals)
    seed = stored.eval_seed
    # The evaluation ran with the run's torch thread count; matching it keeps the actor's
    # float sums in the same order (this sets the process-wide count).
    set_threads(cfg)
    actor, _ = load_actor(run)

    # The evaluation's own set-up and stepping (lunarexp.evaluate.driver), draw for draw.
    sc = setup_scenario(cfg, scenarios[scenario], n, seed)
    env, commands = sc.env, sc.commands
    steps = stored.steps if max_steps is None else min(stored.steps, int(max_steps))
    if check and not np.array_equal(commands[index], stored.command):
        raise ReplayMismatch(
            f"run {run_id} {scenario}/{index}: the seed {seed} gives command "
            f"{commands[index].tolist()}, the database holds {stored.command.tolist()}: the "
            f"command draws changed since the run (recorded with code {run.code_version})"
        )

    tr = _follow(env, actor, sc.obs, steps, index)
    steps = len(tr.force_n)
    contact = stance_from_force(tr.force_n, env.control_dt, StanceRule.from_config(cfg.eval.stance))
    tau, qd = tr.torque_nm, tr.qdot_rad_s
    dev_tau = np.abs(tau - stored.torque_nm[:steps])
    dev_qd = np.abs(qd - stored.qdot_rad_s[:steps])
    replay = Replay(
        run=run,
        scenario=scenario,
        index=int(index),
        eval_seed=seed,
        command=commands[index],
        dt_s=env.control_dt,
        qpos=tr.qpos,
        torque_nm=tau,
        qdot_rad_s=qd,
        base_linvel_b=tr.base_linvel_b,
        yaw_rate_rad_s=tr.yaw_rate_rad_s,
        foot_contact=contact,
        power_total_w=motor_power(tau, qd, motor=DT50M)["total"].sum(axis=-1),
        fell=tr.fell,
        max_dev_torque_nm=float(dev_tau.max(initial=0.0)),
        max_dev_qdot_rad_s=float(dev_qd.max(initial=0.0)),
        model=env.model,
        soil_offset_m=env.soil_offset_m if env.contact.granular else None,
    )
    if check:
        _check_fidelity(replay, stored, dev_tau, dev_qd, atol)
    return replay


@dataclass
class _Followed:
    """One environment's readings over the replayed steps (T = steps until it ended)."""

    qpos: np.ndarray  # (T, nq)
    torque_nm: np.ndarray  # (T, 12)
    qdot_rad_s: np.ndarray  # (T, 12)
    base_linvel_b: np.ndarray  # (T, 3)
    yaw_rate_rad_s: np.ndarray  # (T,)
    force_n: np.ndarray  # (T, 4) vertical foot force
    fell: bool


def _follow(env, actor, obs, steps: int, index: int) -> _Followed:
    """Drive the batch ``steps`` steps (lunarexp.evaluate.driver.drive), keeping environment
    ``index``'s readings until it terminates."""
    qpos = np.zeros((steps, env.model.nq))
    tau = np.zeros((steps, 12))
    qd = np.zeros((steps, 12))
    linvel = np.zeros((steps, 3))
    yaw_rate = np.zeros(steps)
    force = np.zeros((steps, 4))
    fell = False
    for t, rec in enumerate(drive(env, actor, obs, steps)):
        snap = rec.snapshot
        qpos[t] = rec.qpos[index]  # before the reset of a traversal that fell this step
        tau[t] = snap.torque_nm[index]
        qd[t] = snap.qdot[index]
        linvel[t] = snap.base_linvel_b[index]
        yaw_rate[t] = snap.base_angvel_b[index, 2]
        force[t] = rec.foot_normal_force_n[index]
        if rec.terminated[index]:
            fell = True
            steps = t + 1
            break
    return _Followed(
        qpos[:steps], tau[:steps], qd[:steps], linvel[:steps], yaw_rate[:steps], force[:steps], fell
    )


def _check_fidelity(replay: Replay, stored: StoredRollout, dev_tau, dev_qd, atol: float) -> None:
    run = replay.run
    where = f"run {run.id} ({run.contact}) {replay.scenario}/{replay.index}"
    why = (
        f"the run was recorded with code {run.code_version}; a changed environment, "
        f"contact model, robot model or policy since then breaks the replay"
    )
    if replay.max_dev_torque_nm > atol or replay.max_dev_qdot_rad_s > atol:
        first = int(np.argmax((dev_tau > atol).any(axis=1) | (dev_qd > atol).any(axis=1)))
        raise ReplayMismatch(
            f"{where}: the replay leaves the stored joint_samples from step {first} on: "
            f"max |torque - stored| = {replay.max_dev_torque_nm:.3g} N m, max |qdot - stored| "
            f"= {replay.max_dev_qdot_rad_s:.3g} rad/s (tolerance {atol:g}); {why}"
        )
    ended = replay.fell or replay.steps == stored.steps
    if ended and (replay.fell, replay.steps) != (stored.fell, stored.steps):
        raise ReplayMismatch(
            f"{where}: the replay {'fell' if replay.fell else 'did not fall'} after "
            f"{replay.steps} steps, the stored traversal {'fell' if stored.fell else 'ran'} "
            f"{stored.steps} steps; {why}"
        )
