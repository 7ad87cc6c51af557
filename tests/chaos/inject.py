"""Run ``lunarexp`` or ``lunarexp-eval`` and SIGKILL it at one chosen moment.

    python tests/chaos/inject.py PROGRAM MOMENT [arguments of PROGRAM...]

``PROGRAM`` is ``lunarexp`` or ``lunarexp-eval``; ``MOMENT`` is ``KIND:N:PHASE[:FRACTION]``,
the N-th (from 1) write of ``KIND`` in this process:

- ``train``: an iteration's row (``write_iteration``);
- ``evaluate``: a batch of rollouts with their samples (``store_rollouts``);
- ``checkpoint``: a checkpoint file (``save_checkpoint``);
- ``migrate``: the schema transaction of opening the database (``init_db``: creating,
  migrating or accepting the schema);

and ``PHASE`` where in it the process dies:

- ``before``: the write has not started;
- ``partial`` (evaluate): inside its transaction, after the first batch of samples;
- ``inside`` (train, evaluate, migrate): every statement ran, the transaction is not
  committed;
- ``after``: the write is done (committed, or the checkpoint renamed), nothing after it
  ran (for a checkpoint: the database has not recorded it);
- ``torn`` (checkpoint): the temporary file holds the first FRACTION of its bytes.

The kill is the process's own ``SIGKILL`` at that call, so the moment does not depend on
timing; the process says it on stderr first (``chaos: SIGKILL at ...``). A moment the
process never reaches lets it finish normally: the caller sees exit status 0, not -9.
"""

from __future__ import annotations

import io
import os
import signal
import sys
from contextlib import contextmanager

PROGRAMS = {"lunarexp": "lunarexp.cli.main", "lunarexp-eval": "lunarexp.cli.eval"}
PHASES = {
    "train": ("before", "inside", "after"),
    "evaluate": ("before", "partial", "inside", "after"),
    "checkpoint": ("before", "torn", "after"),
    "migrate": ("before", "inside"),
}


def parse_moment(text: str) -> tuple[str, int, str, float]:
    """(kind, n, phase, fraction) of ``KIND:N:PHASE[:FRACTION]``; ValueError otherwise."""
    parts = text.split(":")
    if len(parts) not in (3, 4):
        raise ValueError(f"moment {text!r}: expected KIND:N:PHASE[:FRACTION]")
    kind, n, phase = parts[0], int(parts[1]), parts[2]
    fraction = float(parts[3]) if len(parts) == 4 else 0.5
    if kind not in PHASES or phase not in PHASES[kind] or n < 1 or not 0 <= fraction < 1:
        raise ValueError(f"moment {text!r}: unknown kind or phase, or N < 1")
    return kind, n, phase, fraction


def _die(what: str) -> None:
    print(f"chaos: SIGKILL at {what}", file=sys.stderr, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)


class _Armed:
    """Which hook inside the current write kills the process (set for the N-th call)."""

    phase: str | None = None


def install(moment: str) -> None:
    """Patch the write of ``moment`` (module docstring) to kill the process there."""
    import lunarexp.db.migrations as migrations
    import lunarexp.db.train_sink as train_sink
    import lunarexp.db.writes as writes
    import lunarexp.evaluate.traversals as traversals
    import lunarexp.train.checkpoints as checkpoints
    import lunarexp.train.trainer as trainer

    kind, n, phase, fraction = parse_moment(moment)
    label = f"{kind} #{n} ({phase}{f' {fraction:.2f}' if phase == 'torn' else ''})"
    armed = _Armed()
    calls = [0]

    def wrap(module, name: str, inside_ends: bool = False) -> None:
        """Count the calls of ``module.name``; ``inside_ends``: the call's own end is
        still inside its transaction (``inside`` kills there)."""
        real = getattr(module, name)

        def counted(*args, **kwargs):
            calls[0] += 1
            if calls[0] != n:
                return real(*args, **kwargs)
            if phase == "before":
                _die(label)
            armed.phase = phase
            try:
                out = real(*args, **kwargs)
            finally:
                armed.phase = None
            if phase == "after" or (phase == "inside" and inside_ends):
                _die(label)
            return out

        setattr(module, name, counted)

    real_begin_write = writes.begin_write

    @contextmanager
    def begin_write(engine):
        with real_begin_write(engine) as conn:
            yield conn
            if armed.phase == "inside":
                _die(label)  # every statement ran; COMMIT has not

    real_bulk_insert = writes.bulk_insert

    def bulk_insert(*args, **kwargs):
        real_bulk_insert(*args, **kwargs)
        if armed.phase == "partial":
            _die(label)

    real_open = open

    def tearing_open(path, mode="r", *args, **kwargs):
        if armed.phase != "torn":
            return real_open(path, mode, *args, **kwargs)
        return _Tearing(path, fraction, label, real_open)

    writes.begin_write = begin_write
    writes.bulk_insert = bulk_insert
    checkpoints.open = tearing_open  # the module's own name shadows the builtin
    if kind == "train":
        wrap(train_sink, "write_iteration")
    elif kind == "evaluate":
        wrap(traversals, "store_rollouts")
    elif kind == "migrate":
        # init_db runs it inside the schema transaction, which commits after it returns.
        wrap(migrations, "_init_in_transaction", inside_ends=True)
    else:
        wrap(trainer, "save_checkpoint")


class _Tearing(io.BytesIO):
    """A file that keeps what torch writes; at the end of the save (its flush) it puts the
    first ``fraction`` of those bytes into ``path`` and kills the process: a kill in the
    middle of writing the file."""

    def __init__(self, path, fraction: float, label: str, real_open) -> None:
        super().__init__()
        self._path, self._fraction, self._label, self._open = path, fraction, label, real_open

    def flush(self) -> None:
        data = self.getvalue()
        with self._open(self._path, "wb") as f:
            f.write(data[: int(len(data) * self._fraction)])
        _die(f"{self._label}: {int(len(data) * self._fraction)} of {len(data)} bytes written")


def main(argv: list[str]) -> None:
    program, moment, *rest = argv
    install(moment)
    module = __import__(PROGRAMS[program], fromlist=["main"])
    sys.argv = [program, *rest]
    module.main()


if __name__ == "__main__":
    main(sys.argv[1:])
