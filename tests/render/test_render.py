"""Offscreen frames, clips, replay fidelity and comparisons on a tiny real record."""

from __future__ import annotations

import base64
import io
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from sqlalchemy import create_engine, text

LUNAREXP_VIDEO = str(Path(sys.executable).parent / "lunarexp-video")


def _orange(frame: np.ndarray) -> np.ndarray:
    """Pixels of the base's colour (rgba 0.85, 0.55, 0.2, lit: about 212, 137, 50): red high,
    blue low, green in between. Not the soil (about 200, 180, 137: red - blue 63) nor a
    swing foot (0.85, 0.15, 0.15: green under 0.4 red)."""
    f = frame.astype(int)
    red, green, blue = f[..., 0], f[..., 1], f[..., 2]
    return (red > 120) & (red - blue > 100) & (green > 0.4 * red)


def _assert_shows_the_robot_on_its_ground(frame: np.ndarray) -> None:
    """The base's colour covers at least 0.5 % of the frame (its top alone projects to
    ~2 %, test_track_camera_shows_the_base_and_the_ground_to_the_bottom_edge) and the
    lower half is ground, not the black background (grey ground ~125, soil ~180)."""
    assert _orange(frame).mean() > 0.005
    lower = frame[frame.shape[0] // 2 :]
    assert lower.mean() > 60.0
    assert (lower.max(axis=-1) < 16).mean() < 0.01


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
        rows = (
            conn.execute(text(sql), params).fetchall()
            if sql.lstrip().startswith("select")
            else conn.execute(text(sql), params)
        )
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


@pytest.mark.parametrize("terrain", ["flat", "perlin_gentle"])
def test_track_camera_shows_the_base_and_the_ground_to_the_bottom_edge(gl_backend, terrain):
    from lunarexp.config import compose
    from lunarexp.envs import make_env
    from lunarexp.render.renderer import FrameRenderer
    from lunarexp.robot.model import FOOT_NAMES

    env = make_env(compose([f"terrain={terrain}"]), num_envs=1)
    model, qpos = env.model, env.qpos[0].copy()
    with FrameRenderer(model, 160, 120) as fr:
        ids = fr.geom_ids(qpos)
        frame = fr.render(qpos)
    # The track camera sits 1.6 m behind and 0.9 m above the centre of mass (1.84 m away,
    # 29 degrees up), fovy 45 degrees: 120 rows span 2 x 1.84 x tan(22.5) = 1.52 m, 79 px/m.
    # The 0.3 x 0.3 x 0.1 m base then projects to 0.3 m x (0.3 sin 29 + 0.1 cos 29) m =
    # 24 x 18 px, 2.2 % of the frame; half of that allows for the legs in front of it. It
    # had none: the near clip plane lay 2.1 m out (lunarexp.robot.model.VIEW_EXTENT_M).
    base_share = (ids == model.geom("base").id).mean()
    assert base_share > 0.011, f"the base covers {base_share:.2%} of the frame"
    for foot in FOOT_NAMES:
        assert (ids == model.geom(foot).id).any(), f"{foot} not in the frame"
    # The camera looks 27 degrees down and the frame's top edge is 4.5 degrees below the
    # horizon: every pixel sees a geom, the bottom row the ground.
    assert (ids >= 0).all(), f"{(ids < 0).mean():.1%} of the frame is background"
    ground = np.flatnonzero(model.geom_bodyid == 0)
    assert np.isin(ids[-1], ground).all()
    _assert_shows_the_robot_on_its_ground(frame)


def test_clip_holds_one_frame_per_frame_time(gl_backend, tiny_record, tmp_path):
    import imageio.v3 as iio

    from lunarexp.render.video import render_rollout

    url, runs = tiny_record
    out = tmp_path / "rigid_fast.mp4"
    engine = _engine(url)
    try:
        # The default size: at 96 x 64 the overlay's band covers the whole frame.
        clip = render_rollout(
            engine, runs["rigid"], out, scenario="fast", index=0, width=320, height=240, fps=25
        )
    finally:
        engine.dispose()
    # T steps of 0.02 s shown at 25 fps: frames at 0, 0.04, ... < 0.02 T -> ceil(T / 2)
    # (fast is 25 steps, 13 frames, unless the barely trained policy fell earlier).
    steps = clip.replays[0].steps
    frames = list(iio.imiter(out))
    assert clip.frames == len(frames) == math.ceil(steps / 2)
    assert frames[0].shape == (240, 320, 3)
    for frame in frames:  # as decoded from the MP4
        _assert_shows_the_robot_on_its_ground(frame)
    print(f"render: {clip.render_fps:.1f} frames/s at 320 x 240")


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
    print(
        f"{contact}: max |dtorque| {replay.max_dev_torque_nm:.3g} N m, "
        f"max |dqdot| {replay.max_dev_qdot_rad_s:.3g} rad/s over {replay.steps} steps"
    )
    ((duration_s, dt_s, fell),) = _sql(
        url,
        "select duration_s, dt_s, fell from rollouts where run_id = :r and scenario = "
        "'slow' and \"index\" = 1",
        r=runs[contact],
    )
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
    ((rollout_id,),) = _sql(
        copy,
        "select id from rollouts where run_id = :r and scenario = 'fast' and \"index\" = 0",
        r=runs["rigid"],
    )
    _sql(
        copy,
        "update joint_samples set torque_nm = torque_nm + 0.01 "
        "where rollout_id = :r and step = 10 and joint = 'rl_knee'",
        r=rollout_id,
    )
    engine = _engine(copy)
    try:
        with pytest.raises(ReplayMismatch, match=r"from step 10 on.*0\.01 N m"):
            replay_rollout(engine, runs["rigid"], "fast", 0)
    finally:
        engine.dispose()


def test_comparison_shows_rigid_and_soft_side_by_side_on_one_command(
    gl_backend, tiny_record, tmp_path
):
    import imageio.v3 as iio

    from lunarexp.render.video import render_comparison

    url, runs = tiny_record
    out = tmp_path / "compare.mp4"
    engine = _engine(url)
    try:
        clip = render_comparison(
            engine,
            [runs["rigid"], runs["soft"]],
            out,
            scenario="fast",
            index=1,
            width=320,
            height=240,
            fps=25,
            max_seconds=0.2,
        )
    finally:
        engine.dispose()
    rigid, soft = clip.replays
    assert np.array_equal(rigid.command, soft.command)
    frames = list(iio.imiter(out))
    assert len(frames) == clip.frames == 5  # 0.2 s x 25 fps
    assert frames[0].shape == (240, 640, 3)
    for frame in frames:
        _assert_shows_the_robot_on_its_ground(frame[:, :320])  # rigid
        _assert_shows_the_robot_on_its_ground(frame[:, 320:])  # soft, on its soil


def test_comparison_refuses_runs_with_different_commands(tiny_record, tmp_path):
    from lunarexp.render.replay import ReplayMismatch
    from lunarexp.render.video import render_comparison

    url, runs = tiny_record
    copy = _copy_record(url, tmp_path)
    _sql(
        copy, "update rollouts set cmd_vy_m_s = cmd_vy_m_s + 0.1 where run_id = :r", r=runs["soft"]
    )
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
    for clip in clips:  # frames at 0 and 0.04 s: the still is the second, step 2 (t 0.06 s)
        still = np.asarray(Image.open(clip.path.with_suffix(".png")))
        np.testing.assert_array_equal(still, clip.still)
        assert still.shape == (48, 64, 3) and clip.still_time_s == pytest.approx(0.06)


def test_report_page_shows_one_still_per_video_with_the_robot_on_its_ground(
    gl_backend, tiny_record, tmp_path
):
    from lunarexp.cli.report import main

    url, _ = tiny_record
    out = tmp_path / "report"
    assert main(["--db", url, "--out", str(out), "--html", "--no-plots", "--videos"]) == 0
    text = (out / "report.html").read_text(encoding="utf-8")
    section = re.search(r'<section id="stills">(.*?)</section>', text, re.S).group(1)
    labels = re.findall(r"<figcaption>(.*?); video <code>(.*?)</code>", section)
    assert [video for _, video in labels] == [
        f"{c}_{s}.mp4" for c in ("rigid", "soft") for s in ("slow", "fast")
    ]
    stills = re.findall(r'src="data:image/png;base64,([^"]+)"', section)
    assert len(stills) == 4
    for label, data in zip(labels, stills, strict=True):
        frame = np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))
        assert frame.shape == (240, 320, 3), label
        _assert_shows_the_robot_on_its_ground(frame)


@pytest.mark.slow
def test_video_cli_reports_fidelity_and_writes_the_file(gl_backend, tiny_record, tmp_path):
    url, runs = tiny_record
    out = tmp_path / "cli.mp4"
    proc = subprocess.run(
        [
            LUNAREXP_VIDEO,
            "--db",
            url,
            "--run",
            str(runs["soft"]),
            "--scenario",
            "fast",
            "--index",
            "1",
            "--out",
            str(out),
            "--width",
            "64",
            "--height",
            "48",
            "--max-seconds",
            "0.2",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "max |dtorque| 0 N m" in proc.stdout and f"wrote {out}" in proc.stdout
    assert out.stat().st_size > 0


def test_video_cli_rejects_odd_sizes(capsys):
    from lunarexp.cli.video import main

    assert main(["--db", "sqlite:////nonexistent/runs.db", "--run", "1", "--width", "99"]) == 2
    assert "even" in capsys.readouterr().err
