"""``lunarexp-export``: write a run's trained actor, observation normaliser included.

    lunarexp-export --db URL --run ID --format onnx|jit [--out PATH]

Input: the raw 66-value ``policy`` observation (float32, batch x 66); output: 12 actions.
ONNX names them "obs" and "actions" with a dynamic batch axis; TorchScript takes one tensor.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lunarexp-export", description=__doc__.split("\n")[0])
    p.add_argument("--db", default=DEFAULT_DB_URL, help=f"database URL (default {DEFAULT_DB_URL})")
    p.add_argument("--run", type=int, required=True, help="run id")
    p.add_argument("--format", choices=("onnx", "jit"), required=True)
    p.add_argument(
        "--out",
        type=Path,
        help="output file (default: <artifact_dir>/export/policy_run<ID>.onnx or .pt)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lunarexp-export``; exit status 0 written, 2 bad arguments or a
    database that is missing or cannot be opened, 4 run or checkpoint missing."""
    args = _parser().parse_args(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    # Here, not at the top: the policy export loads torch, MuJoCo and the env (seconds),
    # which --help and bad arguments do not need.
    from lunarexp.cli.database import open_record
    from lunarexp.export import default_export_path, export_actor
    from lunarexp.stored_run import load_actor, load_run

    engine = open_record("lunarexp-export", args.db)
    if engine is None:
        return 2
    try:
        run = load_run(engine, args.run)
        actor, checkpoint = load_actor(run)
    except (LookupError, FileNotFoundError) as exc:
        print(f"lunarexp-export: {exc}", file=sys.stderr)
        return 4
    finally:
        engine.dispose()
    path = export_actor(actor, args.out or default_export_path(run, args.format), args.format)
    print(f"wrote {path} ({args.format}) from {checkpoint} (run {run.id}, {run.contact})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
