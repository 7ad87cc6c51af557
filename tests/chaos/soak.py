"""The chaos soak: kill chains (:func:`cases.kill_chain`) until a number of faults is
injected, all in one database, then a table of what survived.

    python -m tests.chaos.soak --faults 50 --seed 0 [--folder DIR]

Chain i draws its moments from seed ``SEED + i`` and trains the run ``seed=i`` (a new
run each chain, so the database grows and every audit covers all earlier runs too). A
chain injects a SIGKILL during training, during a checkpoint write and during the home
evaluation's writes, tears a checkpoint file on every other draw, SIGKILLs a
``lunarexp-eval`` of the finished policy, then turns the database back into one of
schema 6 and SIGKILLs a ``lunarexp`` in its migration (the run ``seed=1000 + i``). The
first broken invariant stops the soak with its seed (replay one chain: ``--seed S
--faults 1``); exit status 0 when every audit passed. Each chain takes about 50 s of CPU
on one core (9 short processes).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from .cases import ChaosFailure, kill_chain, migration_kill
from .invariants import audit, sqlite_url

KINDS = (
    "train",
    "checkpoint",
    "torn checkpoint file",
    "evaluate",
    "lunarexp-eval",
    "schema migration",
)


def soak(faults: int, seed: int, folder: Path, say=print) -> tuple[Counter, object, float, int]:
    """(faults by kind, final audit, seconds, chains) after at least ``faults`` faults."""
    injected: Counter = Counter()
    t0 = time.monotonic()
    chain = 0
    while sum(injected.values()) < faults:
        result = kill_chain(folder, seed + chain, run_seed=chain, eval_kill=True, say=say)
        injected.update(result.faults)
        if sum(injected.values()) < faults:
            migrated = migration_kill(folder, seed + chain, run_seed=1000 + chain, say=say)
            injected.update(migrated.faults)
            result = migrated
        chain += 1
        say(f"chain {chain}: {sum(injected.values())} faults so far; {result.final.summary()}")
    return injected, audit(sqlite_url(folder)), time.monotonic() - t0, chain


def table(injected: Counter, final, seconds: float, chains: int) -> str:
    lines = ["fault (SIGKILL unless said)        injected", "-" * 44]
    lines += [f"{kind:<34} {injected[kind]:>8}" for kind in KINDS]
    lines += [
        f"{'total':<34} {sum(injected.values()):>8}",
        "",
        f"chains (one run each)              {chains:>8}",
        f"runs completed                     {final.runs_completed:>8}",
        f"evaluations completed              {final.evaluations_by_status['completed']:>8}",
        f"rows checked                       {final.rows_found:>8}",
        f"rows lost                          {final.rows_lost:>8}",
        f"duplicates                         {final.duplicates:>8}",
        f"integrity (PRAGMA integrity_check) {final.integrity:>8}",
        f"problems                           {len(final.problems):>8}",
        f"wall time                          {seconds:>7.0f}s",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.chaos.soak", description=__doc__)
    parser.add_argument("--faults", type=int, default=50, help="faults to inject (at least)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first chain")
    parser.add_argument("--folder", type=Path, help="where the database goes (default: a temp)")
    args = parser.parse_args(argv)
    folder = args.folder or Path(tempfile.mkdtemp(prefix="lunarexp-soak-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"soak: {args.faults} faults from seed {args.seed} in {folder}", flush=True)
    try:
        injected, final, seconds, chains = soak(
            args.faults, args.seed, folder, say=lambda line: print(line, flush=True)
        )
    except ChaosFailure as exc:
        print(f"soak: FAILED: {exc}", file=sys.stderr)
        return 1
    print(table(injected, final, seconds, chains))
    return 0 if final.ok else 1


if __name__ == "__main__":
    sys.exit(main())
