"""``lunarexp-view``: drive a run's policy interactively in MuJoCo's viewer.

    lunarexp-view --db URL --run ID

Keys (viewer window): Up/Down vx +-, Left/Right vy +-, Q/E yaw rate +-, Space stop; each
press steps the command by a tenth of the training command range. The robot walks the
run's evaluation terrain. Needs a display (DISPLAY or WAYLAND_DISPLAY); without one it
exits with code 2 (render videos with ``lunarexp-video`` instead).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time

import numpy as np

from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env

EXIT_NO_DISPLAY = 2

# GLFW key codes (the viewer passes them to key_callback).
_KEY_UP, _KEY_DOWN, _KEY_LEFT, _KEY_RIGHT = 265, 264, 263, 262
_KEY_Q, _KEY_E, _KEY_SPACE = 81, 69, 32


def has_display() -> bool:
    """Whether a display is set (DISPLAY or WAYLAND_DISPLAY), so the viewer can open a window."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class KeyboardCommand:
    """Base-frame velocity command (vx, vy m/s; yaw rate rad/s) set from the viewer's keys."""

    def __init__(self, limits: np.ndarray):
        self.limits = np.asarray(limits, float)  # (3,) largest |command| per axis
        self.step = self.limits / 10.0
        self._cmd = np.zeros(3)
        self._lock = threading.Lock()

    def on_key(self, key: int) -> None:
        moves = {
            _KEY_UP: (0, 1),
            _KEY_DOWN: (0, -1),
            _KEY_LEFT: (1, 1),
            _KEY_RIGHT: (1, -1),
            _KEY_Q: (2, 1),
            _KEY_E: (2, -1),
        }
        with self._lock:
            if key == _KEY_SPACE:
                self._cmd[:] = 0.0
            elif key in moves:
                axis, sign = moves[key]
                self._cmd[axis] = np.clip(
                    self._cmd[axis] + sign * self.step[axis], -self.limits[axis], self.limits[axis]
                )

    def value(self) -> np.ndarray:
        with self._lock:
            return self._cmd.copy()


def _command_limits(cfg) -> np.ndarray:
    """Largest |vx|, |vy|, |yaw rate| of the training commands (env.cmd_*_range)."""
    env = cfg.env
    return np.array(
        [
            max(abs(float(v)) for v in r)
            for r in (env.cmd_vx_range, env.cmd_vy_range, env.cmd_yaw_rate_range)
        ]
    )


def _run_viewer(engine, run_id: int) -> int:
    # Here, after main's display check: MuJoCo's viewer (GLFW), torch and the env load in
    # seconds, and the viewer needs a display.
    import mujoco
    import mujoco.viewer

    from lunarexp.evaluate.driver import drive, prepare_env
    from lunarexp.stored_run import load_actor, load_run

    run = load_run(engine, run_id)
    actor, _ = load_actor(run)
    env = prepare_env(run.cfg, 1, int(run.cfg.seed), max_steps=None)  # no time-outs
    keys = KeyboardCommand(_command_limits(run.cfg))
    env.set_commands(keys.value()[None])
    obs, _ = env.reset()
    data = mujoco.MjData(env.model)

    def take_keys(_t, _obs):
        env.set_commands(keys.value()[None])
        return env.get_observations()

    with mujoco.viewer.launch_passive(env.model, data, key_callback=keys.on_key) as viewer:
        due = time.perf_counter()
        for rec in drive(env, actor, obs, before_step=take_keys):
            if not viewer.is_running():
                break
            with viewer.lock():
                data.qpos[:] = rec.qpos[0]  # the step's state, before a fall's respawn
                mujoco.mj_forward(env.model, data)
            viewer.sync()
            due += env.control_dt  # real time, one control step per frame
            time.sleep(max(0.0, due - time.perf_counter()))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lunarexp-view``; exit status 0 closed, 2 no display or a database
    that is missing or cannot be opened, 4 run missing."""
    p = argparse.ArgumentParser(prog="lunarexp-view", description=__doc__.split("\n")[0])
    p.add_argument("--db", default=DEFAULT_DB_URL, help=f"database URL (default {DEFAULT_DB_URL})")
    p.add_argument("--run", type=int, required=True, help="run id")
    args = p.parse_args(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    if not has_display():
        print(
            "lunarexp-view: no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so the "
            "interactive viewer cannot open; use lunarexp-video instead (lunarexp-video "
            f"--db {args.db} --run {args.run})",
            file=sys.stderr,
        )
        return EXIT_NO_DISPLAY
    from lunarexp.cli.database import open_record  # after the display check (see _run_viewer)

    engine = open_record("lunarexp-view", args.db)
    if engine is None:
        return 2
    try:
        return _run_viewer(engine, args.run)
    except (LookupError, FileNotFoundError) as exc:
        print(f"lunarexp-view: {exc}", file=sys.stderr)
        return 4
    finally:
        engine.dispose()


if __name__ == "__main__":
    sys.exit(main())
