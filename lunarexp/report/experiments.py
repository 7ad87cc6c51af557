"""Which runs one report compares: experiments, families and arms.

An *experiment* is a run's resolved config less its seed (and less what never changes a
result, ``RUN_IRRELEVANT_KEYS``: paths, threads, the database): its runs are one recipe
trained once per seed. A rigid run ignores the keys only a granular run reads
(:func:`contact_only_keys`: the soil phase, the transfer from the twin), so its
experiment leaves them out too.

A *family* is the experiments that differ in the contact model alone: an experiment less
the ``contact`` node, those keys and :data:`SOIL_PHASE_ON_RIGID`. A soft run and its
rigid twin (:func:`lunarexp.pipeline.twin_config`: the soft config with the rigid preset,
the granular-only keys at their preset's values and no soil phase on rigid ground) are
one family, and so are the soft runs that share one twin (another zeta, a longer soil
phase) and the budget-matched rigid control (the soil phase on rigid ground). The report
compares the *arms* of one family: each arm one experiment, named by its contact
(``soft``; ``rigid [curriculum.soil_phase_on_rigid=true]`` for the control), with the
keys that tell it apart where one name has several (``soft [contact.zeta=2.15e+07]``).

:func:`select_experiment` takes the runs a filter selected. More than one family is
refused (:class:`MixedExperiments`: one line with the keys that differ and the
``--config`` filters that select each family); two runs of one arm with one seed count
once (the newest, highest id; :attr:`Selection.notes` names the others).
"""

from __future__ import annotations

import hashlib
import json
import shlex
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import pandas as pd
from sqlalchemy import Connection

from lunarexp.config import hashable_config
from lunarexp.config.schema import GRANULAR_ONLY_KEYS, SOIL_SPEED_KEYS
from lunarexp.contact.model import is_granular, trains_soil_phase
from lunarexp.report.filters import ConfigMatch, Filter, config_literal
from lunarexp.report.published import published_refusal
from lunarexp.report.queries import run_configs
from lunarexp.report.tables.common import REFERENCE_CONTACT

KEY_CHARS = 8
"""Hex digits of the experiment and family keys shown (of their sha256)."""

SELECTOR_KEYS = (
    "scale.name",
    "terrain.name",
    "scale.iterations",
    "scale.num_envs",
    "scale.eval_traversals",
)
"""Config keys tried first when a message names the ``--config`` filter of a family."""

SOIL_PHASE_ON_RIGID = "curriculum.soil_phase_on_rigid"
"""The key that makes a rigid run the budget-matched control; its twin has it false
(:func:`lunarexp.pipeline.twin_config`), so a family leaves it out."""


class MixedExperiments(ValueError):
    """The selected runs belong to more than one experiment family."""


def flatten_config(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted path -> value of every leaf of a nested config (lists are leaves)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(flatten_config(value, path + "."))
        else:
            out[path] = value
    return out


def granular_config(config: Mapping[str, Any]) -> bool:
    """Whether a stored config is a granular run's (False where it names no known model)."""
    try:
        return is_granular(config)
    except (KeyError, TypeError):
        return False


def soil_phase_config(config: Mapping[str, Any]) -> bool:
    """Whether a stored config's run trains as a soil phase (a granular run, or the rigid
    control; False where it names no known model): it reads the granular-only keys."""
    try:
        return trains_soil_phase(config)
    except (KeyError, TypeError):
        return False


def contact_only_keys(config: Mapping[str, Any]) -> tuple[str, ...]:
    """Keys outside ``contact`` that only a granular run reads: the granular-only keys
    (their role in the schema, lunarexp.config.roles), and the speed draw's keys where a
    rigid run ignores them (``env.cmd_speed_soil_only``, or no speed draw at all:
    ``env.cmd_speed_max_m_s`` null)."""
    env = config.get("env") or {}
    ignored = bool(env.get("cmd_speed_soil_only")) or env.get("cmd_speed_max_m_s") is None
    return (*GRANULAR_ONLY_KEYS, *(SOIL_SPEED_KEYS if ignored else ()))


def _drop(config: dict[str, Any], key: str) -> None:
    """Remove the dotted ``key``, and the groups it leaves empty (a config that lacks the
    group says the same)."""
    head, _, rest = key.partition(".")
    if not rest:
        config.pop(head, None)
        return
    node = config.get(head)
    if isinstance(node, dict):
        _drop(node, rest)
        if not node:
            config.pop(head)


def experiment_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a stored config that makes a run's experiment (module docstring)."""
    out = hashable_config(dict(config))
    out.pop("seed", None)
    if not soil_phase_config(config):
        for key in contact_only_keys(config):
            _drop(out, key)
    return out


def family_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a stored config that makes a run's family (module docstring)."""
    out = experiment_config(config)
    out.pop("contact", None)
    for key in (*contact_only_keys(config), SOIL_PHASE_ON_RIGID):
        _drop(out, key)
    return out


def _digest(value: Any) -> str:
    blob = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:KEY_CHARS]


def run_keys(contact: str, config: Mapping[str, Any]) -> tuple[str, str]:
    """(family, experiment) keys of a run: ``KEY_CHARS`` hex digits of the sha256 of its
    family and experiment configs (the experiment's with the run's contact column, which
    a stored config names too)."""
    return (
        _digest(family_config(config)),
        _digest({"contact_column": contact, "config": experiment_config(config)}),
    )


def _value_text(value: Any) -> str:
    return format(value, ".6g") if isinstance(value, float) else config_literal(value)


def arm_name(contact: str, config: Mapping[str, Any]) -> str:
    """The name of a run's arm before its variants are told apart: the contact, and for
    the rigid control ``rigid [curriculum.soil_phase_on_rigid=true]``."""
    control = soil_phase_config(config) and not granular_config(config)
    return f"{contact} [{SOIL_PHASE_ON_RIGID}=true]" if control else str(contact)


def arm_labels(runs: pd.DataFrame) -> dict[str, str]:
    """Experiment key -> arm label for the runs of one family (columns contact, config,
    experiment, arm_name): the arm name, with the differing keys where it has several
    experiments (at most two keys; else the experiment key)."""
    labels = {}
    for name, grp in runs.groupby("arm_name", sort=True):
        experiments = grp.drop_duplicates("experiment")
        if len(experiments) == 1:
            labels[experiments["experiment"].iloc[0]] = str(name)
            continue
        flat = {
            e: flatten_config(experiment_config(c))
            for e, c in zip(experiments["experiment"], experiments["config"], strict=True)
        }
        differing = _differing_keys(flat.values())
        for e, f in flat.items():
            shown = ", ".join(f"{k}={_value_text(f.get(k, '(absent)'))}" for k in differing)
            labels[e] = f"{name} [{shown}]" if len(differing) <= 2 else f"{name} [{e}]"
        if len(set(labels[e] for e in flat)) < len(flat):
            labels.update({e: f"{name} [{e}]" for e in flat})
    return labels


def _differing_keys(flats: Iterable[Mapping[str, Any]]) -> list[str]:
    flats = list(flats)
    keys = sorted(set().union(*flats))
    return [
        k
        for k in keys
        if len({json.dumps(f.get(k, "(absent)"), sort_keys=True, default=str) for f in flats}) > 1
    ]


@dataclass
class Selection:
    """The runs of one report: one experiment family, one run per arm and seed."""

    runs: pd.DataFrame
    """One row per selected run: id, contact, seed, config, study_name, trial_number,
    family, experiment, arm_name, arm (:func:`arm_labels`) and ``kept`` (False: another
    run of its arm and seed counts)."""
    filter: Filter
    """The report's filter restricted to the kept runs."""

    @property
    def kept(self) -> pd.DataFrame:
        """The runs that count."""
        return self.runs[self.runs["kept"]]

    @property
    def arms(self) -> dict[int, str]:
        """Run id -> arm label, for every selected run."""
        return dict(zip(self.runs["id"].astype(int), self.runs["arm"], strict=True))

    @property
    def family(self) -> str:
        """The family key."""
        return str(self.runs["family"].iloc[0])

    @property
    def family_config(self) -> dict[str, Any]:
        """The config the family's runs share (:func:`family_config`)."""
        return family_config(self.runs["config"].iloc[0])

    @property
    def scale_name(self) -> str | None:
        """``scale.name`` of the family, None where the configs record none."""
        name = (self.family_config.get("scale") or {}).get("name")
        return None if name is None else str(name)

    @property
    def published_refusal(self) -> str | None:
        """Why these runs are not set beside the publication (None: they are)."""
        return published_refusal(self.scale_name)

    def describe(self) -> str:
        """One sentence: the family, its scale and terrain, and each arm's runs and seeds."""
        arms = []
        kept = self.kept
        order = sorted(kept["arm"].unique(), key=lambda a: (not a.startswith(REFERENCE_CONTACT), a))
        for arm in order:
            grp = kept[kept["arm"] == arm]
            arms.append(
                f"{arm} = experiment {grp['experiment'].iloc[0]} "
                f"({_listed('run', grp['id'])}; {_listed('seed', sorted(grp['seed']))})"
            )
        studies = sorted(
            {
                f"{s}/{'' if pd.isna(t) else int(t)}"
                for s, t in zip(kept["study_name"], kept["trial_number"], strict=True)
                if isinstance(s, str)
            }
        )
        study = f", study/trial {', '.join(studies)}" if studies else ""
        return (
            f"Experiment family {self.family}: {scale_text(self.family_config)}, terrain "
            f"{_named(self.family_config, 'terrain')}{study}; arms: {'; '.join(arms)}."
        )

    @property
    def notes(self) -> list[str]:
        """:meth:`describe`; that no arm is the reference where the reference contact has
        several experiments; one note per run left out as a second run of its seed."""
        notes = [self.describe()]
        references = sorted(
            self.kept.loc[self.kept["arm_name"] == REFERENCE_CONTACT, "arm"].unique()
        )
        if len(references) > 1:
            notes.append(
                f"{REFERENCE_CONTACT} has {len(references)} experiments here "
                f"({', '.join(references)}), so no arm is the reference and no "
                f"difference against {REFERENCE_CONTACT} is computed: narrow the "
                "selection to one of them."
            )
        for r in self.runs[~self.runs["kept"]].itertuples(index=False):
            counted = self.kept[(self.kept["arm"] == r.arm) & (self.kept["seed"] == r.seed)]
            notes.append(
                f"Run {r.id} ({r.arm}, seed {r.seed}) is left out: run "
                f"{int(counted['id'].iloc[0])} is the same experiment and seed, and "
                "a seed counts once (the newest run)."
            )
        return notes


def _listed(noun: str, values: Iterable[Any]) -> str:
    values = [str(v) for v in values]
    return f"{noun}{'' if len(values) == 1 else 's'} {', '.join(values)}"


def _named(config: Mapping[str, Any], group: str) -> str:
    name = (config.get(group) or {}).get("name")
    return "not recorded" if name is None else f"'{name}'"


def scale_text(config: Mapping[str, Any]) -> str:
    """ "scale 'quick' (600 iterations, 256 envs, 10 traversals per scenario)" from a
    config's ``scale`` node (what it records of it)."""
    scale = config.get("scale") or {}
    parts = [
        f"{scale[k]} {label}"
        for k, label in (
            ("iterations", "iterations"),
            ("num_envs", "envs"),
            ("eval_traversals", "traversals per scenario"),
        )
        if scale.get(k) is not None
    ]
    if scale.get("eval_duration_scale") not in (None, 1, 1.0):
        parts.append(f"traversals {scale['eval_duration_scale']:g} x the report's length")
    return f"scale {_named(config, 'scale')}" + (f" ({', '.join(parts)})" if parts else "")


def with_keys(runs: pd.DataFrame) -> pd.DataFrame:
    """``runs`` (columns contact, config) with ``family`` and ``experiment`` (:func:`run_keys`)."""
    keys = [run_keys(c, cfg) for c, cfg in zip(runs["contact"], runs["config"], strict=True)]
    return runs.assign(family=[k[0] for k in keys], experiment=[k[1] for k in keys])


def select_experiment(conn: Connection, flt: Filter, run_ids: Iterable[int]) -> Selection:
    """The :class:`Selection` of the runs ``run_ids`` (those ``flt`` selected); raises
    :class:`MixedExperiments` when they belong to more than one family."""
    runs = with_keys(run_configs(conn, run_ids))
    if runs["family"].nunique() > 1:
        raise MixedExperiments(mixed_message(runs))
    runs["arm_name"] = [
        arm_name(c, cfg) for c, cfg in zip(runs["contact"], runs["config"], strict=True)
    ]
    runs["arm"] = runs["experiment"].map(arm_labels(runs))
    newest = runs.groupby(["arm", "seed"])["id"].transform("max")
    runs["kept"] = runs["id"] == newest
    return Selection(
        runs=runs.reset_index(drop=True), filter=flt.restricted(runs.loc[runs["kept"], "id"])
    )


def mixed_message(runs: pd.DataFrame) -> str:
    """One line: how many families, the config keys they differ in, and per family the
    ``--config`` filters that select it, with its run count."""
    families = {f: family_config(c) for f, c in zip(runs["family"], runs["config"], strict=True)}
    flat = {f: flatten_config(cfg) for f, cfg in families.items()}
    differing = sorted(
        _differing_keys(flat.values()),
        key=lambda k: (SELECTOR_KEYS.index(k) if k in SELECTOR_KEYS else len(SELECTOR_KEYS), k),
    )
    counts = runs["family"].value_counts()
    listed = []
    for f in sorted(flat, key=lambda f: (-counts[f], f))[:4]:
        chosen = _selector(f, families, flat, differing)
        how = (
            " ".join(f"--config {shlex.quote(c.text)}" for c in chosen)
            if chosen
            else "(no --config filter tells it apart)"
        )
        listed.append(f"{how} ({counts[f]} run{'' if counts[f] == 1 else 's'})")
    more = f"; {len(flat) - 4} more" if len(flat) > 4 else ""
    keys = ", ".join(differing[:5]) + (
        f" and {len(differing) - 5} more keys" if len(differing) > 5 else ""
    )
    return (
        f"the selected runs are {len(flat)} experiment families, which the report does not "
        f"pool: they differ in {keys}; narrow the selection to one with "
        f"{'; '.join(listed)}{more}"
    )


def _selector(
    family: str, configs: Mapping[str, dict], flat: Mapping[str, dict], keys: list[str]
) -> list[ConfigMatch] | None:
    """The fewest conditions, in ``keys`` order, that hold for ``family`` alone."""
    chosen, matching = [], set(configs)
    for key in keys:
        if key not in flat[family]:
            continue
        match = ConfigMatch(key, flat[family][key])
        narrower = {g for g in matching if match.matches(configs[g])}
        if narrower < matching:
            chosen.append(match)
            matching = narrower
        if matching == {family}:
            return chosen
    return None
