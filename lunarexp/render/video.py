"""Videos of replayed traversals: frames with a text overlay, encoded H.264 (yuv420p) by
imageio's ffmpeg.

Frames are taken in real time: frame k shows the state after the control step in progress
at t = k / fps. The overlay gives, per robot: time, commanded and actual base velocity
(base frame, vx and vy in m/s, yaw rate wz in rad/s) and the total electrical power of
its 12 drives in W (report's loss model).
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from PIL import Image, ImageDraw, ImageFont
from sqlalchemy import select

from lunarexp.db import Rollout, Run
from lunarexp.db.evaluations import home_rollout
from lunarexp.render.renderer import FrameRenderer
from lunarexp.render.replay import Replay, ReplayMismatch, replay_rollout, stored_rollout
from lunarexp.stored_run import load_run


@dataclass(frozen=True)
class Clip:
    """A written video and how it was made."""

    path: Path
    frames: int
    width: int
    height: int
    fps: int
    render_fps: float
    """Frames rendered (and overlaid) per second of wall time, encoding excluded."""
    replays: tuple[Replay, ...]
    still: np.ndarray
    """(height, width, 3) uint8: the clip's middle frame, overlay included (the report
    page shows it for the clip)."""
    still_time_s: float
    """Time of the still, as its overlay gives it (end of the control step shown)."""

    def label(self) -> str:
        """What the clip shows: runs, scenario and traversal, the still's time."""
        r = self.replays[0]
        runs = " vs ".join(f"run {x.run.id} ({x.run.contact})" for x in self.replays)
        return f"{runs}, {r.scenario}/{r.index}, t = {self.still_time_s:.2f} s"


def png_bytes(frame: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 frame as PNG file bytes."""
    out = io.BytesIO()
    Image.fromarray(frame).save(out, format="PNG")
    return out.getvalue()


def frame_steps(steps: int, dt_s: float, fps: int) -> np.ndarray:
    """Indices of the control steps shown at ``fps`` over ``steps`` steps of ``dt_s``."""
    times = np.arange(0.0, steps * dt_s - 1e-9, 1.0 / fps)
    return np.minimum((times / dt_s).astype(int), steps - 1)


def overlay_lines(replay: Replay, step: int) -> list[str]:
    """Text on frame ``step``: run, time (s), commanded and actual base velocity (m/s; yaw rate
    rad/s), total power (W)."""
    c = replay.command
    v = replay.base_linvel_b[step]
    return [
        f"run {replay.run.id} {replay.run.contact}  {replay.scenario}/{replay.index}",
        f"t {(step + 1) * replay.dt_s:5.2f} s",
        f"cmd vx {c[0]:+.2f} vy {c[1]:+.2f} wz {c[2]:+.2f}",
        f"act vx {v[0]:+.2f} vy {v[1]:+.2f} wz {replay.yaw_rate_rad_s[step]:+.2f}",
        f"power {replay.power_total_w[step]:6.1f} W"
        + ("  FELL" if replay.fell and step == replay.steps - 1 else ""),
    ]


def draw_overlay(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` with ``lines`` in Pillow's built-in bitmap font on a dark band, top left."""
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    font = ImageFont.load_default(size=10)
    line_h = 12
    width = max(int(draw.textlength(s, font=font)) for s in lines) + 8
    draw.rectangle([0, 0, width, line_h * len(lines) + 4], fill=(0, 0, 0, 150))
    for i, s in enumerate(lines):
        draw.text((4, 2 + line_h * i), s, fill=(255, 255, 255, 255), font=font)
    return np.asarray(image)


def write_video(frames, path: str | Path, fps: int) -> int:
    """Encode an iterable of (H, W, 3) uint8 frames; returns the frame count.

    H.264 in yuv420p halves the chroma resolution, so H and W must be even.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    count = 0
    # macro_block_size=2: keep even sizes as they are (the default 16 rescales them).
    writer = imageio.get_writer(
        str(path),
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=2,
    )
    try:
        for frame in frames:
            h, w = frame.shape[:2]
            if h % 2 or w % 2:
                raise ValueError(f"frame {w} x {h}: H.264 yuv420p needs even width and height")
            writer.append_data(frame)
            count += 1
    finally:
        writer.close()
    return count


def _check_size(width: int, height: int) -> None:
    if width <= 0 or height <= 0 or width % 2 or height % 2:
        raise ValueError(f"video size {width} x {height}: width and height must be even and > 0")


def render_replays(
    replays: list[Replay], path: str | Path, *, width: int = 320, height: int = 240, fps: int = 25
) -> Clip:
    """Video of one or more replays side by side (one ``width`` x ``height`` panel each).

    Panels run on one clock; one that ended (a fall, a shorter traversal) holds its last frame.
    """
    _check_size(width, height)
    dt = replays[0].dt_s
    if any(abs(r.dt_s - dt) > 1e-12 for r in replays):
        raise ValueError("replays with different control rates cannot share a clock")
    shown = frame_steps(max(r.steps for r in replays), dt, fps)
    middle = len(shown) // 2
    still = []
    renderers = []
    elapsed = [0.0]
    try:
        for r in replays:
            renderers.append(FrameRenderer(r.model, width, height, soil_offset_m=r.soil_offset_m))

        def frames():
            for k, step in enumerate(shown):
                t0 = time.perf_counter()
                panels = []
                for r, fr in zip(replays, renderers, strict=True):
                    s = min(int(step), r.steps - 1)
                    img = fr.render(r.qpos[s], r.foot_contact[s])
                    panels.append(draw_overlay(img, overlay_lines(r, s)))
                elapsed[0] += time.perf_counter() - t0
                frame = np.concatenate(panels, axis=1) if len(panels) > 1 else panels[0]
                if k == middle:
                    still.append(frame)
                yield frame

        count = write_video(frames(), path, fps)
    finally:
        for fr in renderers:
            fr.close()
    return Clip(
        path=Path(path),
        frames=count,
        width=width * len(replays),
        height=height,
        fps=fps,
        render_fps=count / max(elapsed[0], 1e-9),
        replays=tuple(replays),
        still=still[0],
        still_time_s=(int(shown[middle]) + 1) * dt,
    )


def _max_steps(max_seconds: float | None, dt_s: float) -> int | None:
    return None if max_seconds is None else max(1, int(round(max_seconds / dt_s)))


def render_rollout(
    engine,
    run_id: int,
    path: str | Path,
    *,
    scenario: str = "slow",
    index: int = 0,
    width: int = 320,
    height: int = 240,
    fps: int = 25,
    max_seconds: float | None = None,
) -> Clip:
    """Replay (fidelity-checked) and render one stored traversal."""
    dt = 1.0 / float(load_run(engine, run_id).cfg.env.control_hz)
    replay = replay_rollout(engine, run_id, scenario, index, max_steps=_max_steps(max_seconds, dt))
    return render_replays([replay], path, width=width, height=height, fps=fps)


def render_comparison(
    engine,
    run_ids: list[int],
    path: str | Path,
    *,
    scenario: str = "slow",
    index: int = 0,
    width: int = 320,
    height: int = 240,
    fps: int = 25,
    max_seconds: float | None = None,
) -> Clip:
    """Runs side by side on the same stored traversal (scenario, index).

    ReplayMismatch when the runs' stored commands differ (runs with different seeds or
    evaluation settings draw different commands for the same scenario and index).
    """
    stored = [stored_rollout(engine, rid, scenario, index) for rid in run_ids]
    for rid, s in zip(run_ids[1:], stored[1:], strict=True):
        if not np.array_equal(s.command, stored[0].command):
            raise ReplayMismatch(
                f"{scenario}/{index}: run {run_ids[0]} was commanded {stored[0].command.tolist()}"
                f" (eval seed {stored[0].eval_seed}), run {rid} {s.command.tolist()} (eval seed "
                f"{s.eval_seed}); the runs differ in seed or evaluation settings"
            )
    dt = 1.0 / float(load_run(engine, run_ids[0]).cfg.env.control_hz)
    replays = [
        replay_rollout(engine, rid, scenario, index, max_steps=_max_steps(max_seconds, dt))
        for rid in run_ids
    ]
    return render_replays(replays, path, width=width, height=height, fps=fps)


def render_report_clips(
    engine,
    out_dir: str | Path,
    *,
    width: int = 320,
    height: int = 240,
    fps: int = 25,
    max_seconds: float | None = 10.0,
) -> list[Clip]:
    """One clip per contact model and scenario: traversal 0 of the first completed run of
    each contact (lowest run id), the first ``max_seconds`` of it (None: all of it).

    Files: ``<out_dir>/<contact>_<scenario>.mp4`` and its still ``<contact>_<scenario>.png``
    (:attr:`Clip.still`). The replay of a paper-scale run steps all ``eval_traversals``
    environments of the scenario's batch, hence the default cut.
    """
    with engine.connect() as conn:
        runs = conn.execute(
            select(Run.id, Run.contact).where(Run.status == "completed").order_by(Run.id)
        ).all()
        first: dict[str, int] = {}
        for rid, contact in runs:
            first.setdefault(contact, rid)
        jobs = []
        for contact, rid in first.items():
            scenarios = (
                conn.execute(
                    select(Rollout.scenario)
                    .where(Rollout.run_id == rid, Rollout.traversal_index == 0, home_rollout())
                    .order_by(Rollout.id)
                )
                .scalars()
                .all()
            )
            jobs.extend((contact, rid, s) for s in scenarios)
    out = Path(out_dir)
    clips = []
    for contact, rid, scenario in jobs:
        clip = render_rollout(
            engine,
            rid,
            out / f"{contact}_{scenario}.mp4",
            scenario=scenario,
            index=0,
            width=width,
            height=height,
            fps=fps,
            max_seconds=max_seconds,
        )
        clip.path.with_suffix(".png").write_bytes(png_bytes(clip.still))
        clips.append(clip)
    return clips
