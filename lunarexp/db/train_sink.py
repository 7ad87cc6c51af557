"""The database as a training sink: one ``train_iterations`` row (and its reward terms)
per iteration, in its own short transaction."""

from __future__ import annotations

from sqlalchemy import Engine

from lunarexp.db.writes import delete_iterations_after, write_iteration


class DatabaseSink:
    """Writes the iterations of run ``run_id``; a (re)start at iteration k first deletes
    the rows after k, since those iterations are trained again."""

    def __init__(self, engine: Engine, run_id: int) -> None:
        self.engine = engine
        self.run_id = run_id

    def start(self, start_iteration: int, total_iterations: int) -> None:
        delete_iterations_after(self.engine, self.run_id, start_iteration)

    def record(self, rec) -> None:
        """``rec``: a :class:`lunarexp.train.sinks.IterationRecord`."""
        write_iteration(self.engine, self.run_id, rec.iteration, **rec.row())

    def close(self) -> None:
        pass
