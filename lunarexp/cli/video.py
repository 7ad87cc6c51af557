"""``lunarexp-video``: replay a stored traversal and render it to an MP4.

    lunarexp-video --db URL --run ID [--scenario slow] [--index K] [--out FILE.mp4]
    lunarexp-video --db URL --compare RUN_A RUN_B [...]   # side by side, same command

Exit codes: 0 written; 2 bad arguments, no GL backend, or a database that is missing or
cannot be opened; 3 the replay does not reproduce the stored samples (code or config
changed since the run); 4 run or rollout not found.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="lunarexp-video",
        description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--db", default=DEFAULT_DB_URL, help=f"database URL (default {DEFAULT_DB_URL})")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--run", type=int, help="run id")
    which.add_argument(
        "--compare",
        type=int,
        nargs="+",
        metavar="RUN",
        help="two or more run ids (e.g. rigid and soft) side by side",
    )
    p.add_argument("--scenario", default="slow", help="evaluation scenario (default slow)")
    p.add_argument("--index", type=int, default=0, help="traversal index in the scenario")
    p.add_argument(
        "--out", type=Path, help="output .mp4 (default: the first run's artifact folder, videos/)"
    )
    p.add_argument("--width", type=int, default=320, help="panel width, even (default 320)")
    p.add_argument("--height", type=int, default=240, help="panel height, even (default 240)")
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument(
        "--max-seconds",
        type=float,
        default=None,
        help="render only the first seconds of the traversal",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lunarexp-video``; returns the exit status (module docstring)."""
    args = _parser().parse_args(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    # Before anything imports mujoco: the GL platform is fixed at its first import.
    from lunarexp.render.renderer import RenderUnavailable, select_gl_backend

    try:
        backend = select_gl_backend()
    except RenderUnavailable as exc:
        print(f"lunarexp-video: {exc}", file=sys.stderr)
        return 2
    if args.compare is not None and len(args.compare) < 2:
        print("lunarexp-video: --compare needs at least two run ids", file=sys.stderr)
        return 2
    if args.width % 2 or args.height % 2 or args.width <= 0 or args.height <= 0:
        print(
            f"lunarexp-video: --width/--height {args.width} x {args.height}: H.264 yuv420p "
            f"needs even sizes",
            file=sys.stderr,
        )
        return 2

    # Only now, after select_gl_backend: these import MuJoCo.
    from lunarexp.cli.database import open_record
    from lunarexp.render.replay import ReplayMismatch
    from lunarexp.render.video import render_comparison, render_rollout
    from lunarexp.stored_run import load_run

    engine = open_record("lunarexp-video", args.db)
    if engine is None:
        return 2
    runs = args.compare or [args.run]
    try:
        out = args.out
        if out is None:
            tag = "_vs_".join(f"run{r}" for r in runs)
            out = (
                load_run(engine, runs[0]).artifact_dir
                / "videos"
                / f"{tag}_{args.scenario}_{args.index}.mp4"
            )
        common = dict(
            scenario=args.scenario,
            index=args.index,
            width=args.width,
            height=args.height,
            fps=args.fps,
            max_seconds=args.max_seconds,
        )
        if args.compare:
            clip = render_comparison(engine, runs, out, **common)
        else:
            clip = render_rollout(engine, args.run, out, **common)
    except ReplayMismatch as exc:
        print(f"lunarexp-video: replay mismatch: {exc}", file=sys.stderr)
        return 3
    except (LookupError, FileNotFoundError) as exc:
        print(f"lunarexp-video: {exc}", file=sys.stderr)
        return 4
    finally:
        engine.dispose()
    for r in clip.replays:
        n = int(r.run.cfg.scale.eval_traversals)
        print(
            f"replayed run {r.run.id} ({r.run.contact}) {r.scenario}/{r.index}: eval seed "
            f"{r.eval_seed}, batch of {n}, {r.steps} steps{' (fell)' if r.fell else ''}; "
            f"vs stored joint_samples max |dtorque| {r.max_dev_torque_nm:.3g} N m, "
            f"max |dqdot| {r.max_dev_qdot_rad_s:.3g} rad/s"
        )
    print(
        f"wrote {clip.path} ({clip.frames} frames, {clip.width}x{clip.height} at {clip.fps} "
        f"fps; rendered at {clip.render_fps:.1f} frames/s with MUJOCO_GL={backend})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
