"""Progress bars that suit where they are written: a live tqdm bar on a terminal; in a log
file (a SLURM job's output, a redirected stderr) one plain line at most every
``LOG_INTERVAL_S`` seconds, since a redrawn bar would pile up as one huge line of carriage
returns. ``runtime.progress=false`` turns them off altogether (callers pass ``enabled``)."""

from __future__ import annotations

import sys
from typing import Any, TextIO

from tqdm import tqdm

LOG_INTERVAL_S = 30.0
"""Seconds between two progress lines in a log file."""


class _Lines:
    """A text stream for tqdm that writes each redraw as a line of its own."""

    def __init__(self, stream: TextIO):
        self.stream = stream

    def write(self, text: str) -> None:
        text = text.replace("\r", "").rstrip("\n")
        if text.strip():
            self.stream.write(text + "\n")

    def flush(self) -> None:
        self.stream.flush()


def progress_bar(total: int, desc: str, *, enabled: bool = True, **kwargs: Any) -> tqdm:
    """A tqdm bar over ``total`` steps on stderr (``kwargs`` as tqdm's: ``initial``, ``unit``,
    ...), live on a terminal, as timed lines in a log, none when not ``enabled``."""
    stream = sys.stderr
    if stream.isatty():
        return tqdm(
            total=total, desc=desc, disable=not enabled, file=stream, dynamic_ncols=True, **kwargs
        )
    return tqdm(
        total=total,
        desc=desc,
        disable=not enabled,
        file=_Lines(stream),
        mininterval=LOG_INTERVAL_S,
        maxinterval=LOG_INTERVAL_S,
        ascii=True,
        dynamic_ncols=False,
        ncols=100,
        **kwargs,
    )
