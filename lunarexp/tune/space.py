"""The search space of a reward-weight study: one log-uniform range per reward term.

A space file (``tune/<name>.yaml``) names a ``base`` reward preset and, per term, the
range of the weight's *magnitude* and the term's sign::

    base: report
    terms:
      action_rate: {sign: -1, low: 0.008, high: 0.8}

The Optuna parameter ``reward.<term>`` holds the magnitude (log-uniform in [low, high]);
the weight is ``sign x magnitude``, so a penalty can never turn into a bonus. Terms not
listed keep the base preset's weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from lunarexp import config
from lunarexp.rewards.terms import TERMS

PARAM_PREFIX = "reward."
_ENTRY_KEYS = {"sign", "low", "high"}


class SpaceError(ValueError):
    """A search-space file that cannot be used (unknown term, bad range, wrong sign)."""


@dataclass(frozen=True)
class WeightRange:
    """Log-uniform range of one term's weight magnitude; the weight is sign x magnitude."""

    term: str
    sign: int
    low: float
    high: float

    @property
    def param(self) -> str:
        """The Optuna parameter name, ``reward.<term>``."""
        return PARAM_PREFIX + self.term


@dataclass(frozen=True)
class SearchSpace:
    name: str
    base: str
    """Reward preset (``conf/reward/<base>.yaml``) the ranges are written around."""
    ranges: tuple[WeightRange, ...]

    def sample(self, trial) -> dict[str, float]:
        """Signed weights by term, suggested on the Optuna ``trial``."""
        return {
            r.term: r.sign * trial.suggest_float(r.param, r.low, r.high, log=True)
            for r in self.ranges
        }

    def weights(self, params: dict[str, float]) -> dict[str, float]:
        """Signed weights by term from a trial's ``params`` (magnitudes by parameter name)."""
        return {r.term: r.sign * float(params[r.param]) for r in self.ranges}

    def to_dict(self) -> dict[str, Any]:
        """The space as plain data (stored on the study to refuse a changed space)."""
        return {
            "base": self.base,
            "terms": {r.term: {"sign": r.sign, "low": r.low, "high": r.high} for r in self.ranges},
        }


def weight_overrides(weights: dict[str, float]) -> list[str]:
    """Hydra overrides ``reward.weights.<term>=<value>`` (repr keeps every digit)."""
    return [f"reward.weights.{term}={float(w)!r}" for term, w in weights.items()]


SPACE_DIR = config.CONF_DIR.parent / "tune"
"""The repository's search spaces, ``tune/<name>.yaml`` (not a run config group)."""


def space_path(name_or_path: str) -> Path:
    """``tune/<name>.yaml`` for a bare name, else the path as given."""
    if name_or_path.endswith((".yaml", ".yml")) or "/" in name_or_path:
        return Path(name_or_path)
    return SPACE_DIR / f"{name_or_path}.yaml"


def load_space(name_or_path: str = "report", conf_dir: Path | None = None) -> SearchSpace:
    """Read and check a space file; raises :class:`SpaceError` naming the file and key."""
    conf_dir = Path(conf_dir or config.CONF_DIR)
    path = space_path(name_or_path)
    if not path.is_file():
        known = sorted(p.stem for p in SPACE_DIR.glob("*.yaml"))
        raise SpaceError(f"search space {name_or_path!r}: no file {path} (known: {known})")
    doc = yaml.safe_load(path.read_text()) or {}
    return parse_space(doc, name=path.stem, where=str(path), conf_dir=conf_dir)


def parse_space(
    doc: dict[str, Any], *, name: str, where: str = "<space>", conf_dir: Path | None = None
) -> SearchSpace:
    """Check a space given as data (see the module docstring)."""
    unknown_top = set(doc) - {"base", "terms"}
    if unknown_top:
        raise SpaceError(f"{where}: unknown keys {sorted(unknown_top)} (expected base, terms)")
    base = str(doc.get("base", "report"))
    base_file = Path(conf_dir or config.CONF_DIR) / "reward" / f"{base}.yaml"
    if not base_file.is_file():
        raise SpaceError(f"{where}: base reward preset {base!r} not found ({base_file})")
    base_weights = (yaml.safe_load(base_file.read_text()) or {}).get("weights") or {}
    terms = doc.get("terms") or {}
    if not isinstance(terms, dict) or not terms:
        raise SpaceError(f"{where}: 'terms' must map at least one reward term to a range")

    ranges = []
    for term, entry in terms.items():
        key = f"{where}: terms.{term}"
        if term not in TERMS:
            raise SpaceError(f"{key}: unknown reward term (known: {', '.join(sorted(TERMS))})")
        if not isinstance(entry, dict) or set(entry) != _ENTRY_KEYS:
            raise SpaceError(f"{key}: must be {{sign: +1|-1, low: >0, high: >low}}, got {entry!r}")
        sign, low, high = entry["sign"], float(entry["low"]), float(entry["high"])
        if sign not in (1, -1):
            raise SpaceError(f"{key}.sign = {sign!r}: must be 1 (tracking) or -1 (penalty)")
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
            raise SpaceError(f"{key}: need 0 < low < high (finite), got [{low}, {high}]")
        base_w = float(base_weights.get(term, 0.0))
        if base_w != 0.0 and math.copysign(1, base_w) != sign:
            raise SpaceError(
                f"{key}.sign = {sign}: the base preset {base!r} has weight "
                f"{base_w}, of the other sign"
            )
        ranges.append(WeightRange(term, int(sign), low, high))
    return SearchSpace(name=name, base=base, ranges=tuple(ranges))
