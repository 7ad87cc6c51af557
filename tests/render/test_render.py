"""Offscreen frames, clips, replay fidelity and comparisons on a tiny real record."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import create_engine, text

LUNAREXP_VIDEO = str(Path(sys.executable).parent / "lunarexp-video")


def _orange(frame: np.ndarray) -> np.ndarray:
    """Pixels of the base's colour (rgba 0.85, 0.55, 0.2: red high, blue low)."""
    f = frame.astype(int)
    return (f[..., 0] > 120) & (f[..., 0] - f[..., 2] > 60)


def _engine(url: str):
    from lunarexp.db import open_db

    return open_db(url)


def _copy_record(url: str, tmp_path: Path) -> str:
    src = url.removeprefix("sqlite:///")
    dst = tmp_path / "copy.db"
    shutil.copy(src, dst)
    return f"sqlite:///{dst}"


def _sql(url: str, sql: str, **params):
    eng = create_engine(url)
    with eng.begin() as conn:
        rows = conn.execute(text(sql), params).fetchall() if sql.lstrip().startswith("select") \
            else conn.execute(text(sql), params)
    eng.dispose()
    return rows


def test_frame_shows_the_robot_and_not_once_it_is_moved_away(gl_backend):
    import mujoco

    from lunarexp.config import compose
    from lunarexp.envs import make_env
    from lunarexp.render.renderer import FrameRenderer

    env = make_env(compose(["terrain=flat"]), num_envs=1)
    qpos = env.qpos[0].copy()
    camera = mujoco.MjvCamera()  # fixed in the world, looking at the spawn point
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = qpos[:3]
    camera.distance, camera.azimuth, camera.elevation = 1.5, 90.0, -30.0
    away = qpos.copy()
    away[0] += 30.0
    with FrameRenderer(env.model, 160, 120, camera=camera) as fixed:
        with_robot = fixed.render(qpos)
        without = fixed.render(away)
    with FrameRenderer(env.model, 160, 120) as track:
        tracked = track.render(away, foot_contact=np.ones(4, bool))

    assert with_robot.shape == (120, 160, 3) and with_robot.dtype == np.uint8
    assert with_robot.std() > 5.0  # not a blank frame
    centre = (slice(30, 90), slice(40, 120))  # the lookat point projects to the centre
    diff = np.abs(with_robot[centre].astype(int) - without[centre].astype(int)).mean()
    assert diff > 10.0
    assert _orange(with_robot[centre]).mean() > 0.02
    assert _orange(without).sum() == 0
    assert _orange(tracked).mean() > 0.01  # the track camera follows the robot away


def test_clip_holds_one_frame_per_frame_time(gl_backend, tiny_record, tmp_path):
    import imageio.v3 as iio

    from lunarexp.render.video import render_rollout

    url, runs = tiny_record
    out = tmp_path / "rigid_fast.mp4"
    engine = _engine(url)
    try:
        clip = render_rollout(engine, runs["rigid"], out, scenario="fast", index=0,
                              width=96, height=64, fps=25)
    finally:
        engine.dispose()
    # T steps of 0.02 s shown at 25 fps: frames at 0, 0.04, ... < 0.02 T -> ceil(T / 2)
    # (fast is 25 steps, 13 frames, unless the barely trained policy fell earlier).
    steps = clip.replays[0].steps
    frames = list(iio.imiter(out))
    assert clip.frames == len(frames) == math.ceil(steps / 2)
    assert frames[0].shape == (64, 96, 3)
    print(f"render: {clip.render_fps:.1f} frames/s at 96 x 64")


@pytest.mark.parametrize("contact", ["rigid", "soft"])
def test_replay_reproduces_the_stored_joint_samples(tiny_record, contact):
    from lunarexp.render.replay import replay_rollout

    url, runs = tiny_record
    engine = _engine(url)
    try:
        # Index 1: the traversal is one env of the scenario's batch, not the first.
        replay = replay_rollout(engine, runs[contact], "slow", 1)
    finally:
        engine.dispose()
    print(f"{contact}: max |dtorque| {replay.max_dev_torque_nm:.3g} N m, "
          f"max |dqdot| {replay.max_dev_qdot_rad_s:.3g} rad/s over {replay.steps} steps")
    (duration_s, dt_s, fell), = _sql(
        url, 'select duration_s, dt_s, fell from rollouts where run_id = :r and scenario = '
        "'slow' and \"index\" = 1", r=runs[contact])
    assert (replay.steps, replay.fell) == (round(duration_s / dt_s), bool(fell))
    # Same code, same config, same seed: deterministic, so bit-equal.
    assert replay.max_dev_torque_nm == 0.0 and replay.max_dev_qdot_rad_s == 0.0
    assert replay.qpos.shape == (replay.steps, replay.model.nq)
    assert np.isfinite(replay.power_total_w).all() and (replay.power_total_w > 0).all()
    assert (replay.soil_offset_m is not None) == (contact == "soft")


def test_replay_fails_loudly_when_the_stored_samples_differ(tiny_record, tmp_path):
    from lunarexp.render.replay import ReplayMismatch, replay_rollout

    url, runs = tiny_record
    copy = _copy_record(url, tmp_path)
    (rollout_id,), = _sql(copy, 'select id from rollouts where run_id = :r and scenario = '
                          "'fast' and \"index\" = 0", r=runs["rigid"])
    _sql(copy, "update joint_samples set torque_nm = torque_nm + 0.01 "
         "where rollout_id = :r and step = 10 and joint = 'rl_knee'", r=rollout_id)
    engine = _engine(copy)
    try:
        with pytest.raises(ReplayMismatch, match=r"from step 10 on.*0\.01 N m"):
            replay_rollout(engine, runs["rigid"], "fast", 0)
    finally:
        engine.dispose()


def test_comparison_shows_rigid_and_soft_side_by_side_on_one_command(gl_backend, tiny_record,
                                                                    tmp_path):
    import imageio.v3 as iio

    from lunarexp.render.video import render_comparison

    url, runs = tiny_record
    out = tmp_path / "compare.mp4"
    engine = _engine(url)
    try:
        clip = render_comparison(engine, [runs["rigid"], runs["soft"]], out, scenario="fast",
                                 index=1, width=96, height=64, fps=25, max_seconds=0.2)
    finally:
        engine.dispose()
    rigid, soft = clip.replays
    assert np.array_equal(rigid.command, soft.command)
    frames = list(iio.imiter(out))
    assert len(frames) == clip.frames == 5  # 0.2 s x 25 fps
    assert frames[0].shape == (64, 192, 3)


def test_comparison_refuses_runs_with_different_commands(tiny_record, tmp_path):
    from lunarexp.render.replay import ReplayMismatch
    from lunarexp.render.video import render_comparison

    url, runs = tiny_record
    copy = _copy_record(url, tmp_path)
    _sql(copy, "update rollouts set cmd_vy_m_s = cmd_vy_m_s + 0.1 where run_id = :r",
         r=runs["soft"])
    engine = _engine(copy)
    try:
        with pytest.raises(ReplayMismatch, match="differ in seed or evaluation settings"):
            render_comparison(engine, [runs["rigid"], runs["soft"]], tmp_path / "x.mp4")
    finally:
        engine.dispose()


def test_report_clips_cover_each_contact_and_scenario(gl_backend, tiny_record, tmp_path):
    from lunarexp.render.video import render_report_clips

    url, _ = tiny_record
    engine = _engine(url)
    try:
        clips = render_report_clips(engine, tmp_path, width=64, height=48, max_seconds=0.08)
    finally:
        engine.dispose()
    names = sorted(c.path.name for c in clips)
    assert names == ["rigid_fast.mp4", "rigid_slow.mp4", "soft_fast.mp4", "soft_slow.mp4"]
    assert all(c.path.stat().st_size > 0 and c.frames == 2 for c in clips)


@pytest.mark.slow
def test_video_cli_reports_fidelity_and_writes_the_file(gl_backend, tiny_record, tmp_path):
    url, runs = tiny_record
    out = tmp_path / "cli.mp4"
    proc = subprocess.run([LUNAREXP_VIDEO, "--db", url, "--run", str(runs["soft"]),
                           "--scenario", "fast", "--index", "1", "--out", str(out),
                           "--width", "64", "--height", "48", "--max-seconds", "0.2"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "max |dtorque| 0 N m" in proc.stdout and f"wrote {out}" in proc.stdout
    assert out.stat().st_size > 0


def test_video_cli_rejects_odd_sizes(capsys):
    from lunarexp.cli.video import main

    assert main(["--db", "sqlite:////nonexistent/runs.db", "--run", "1", "--width", "99"]) == 2
    assert "even" in capsys.readouterr().err
