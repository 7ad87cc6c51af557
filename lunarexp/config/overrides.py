"""Command-line overrides checked against the schema and the preset folders before Hydra
composes them, so a misspelt key or group is one line naming the nearest valid names.

Hydra's own messages for these are several lines, end in exit status 1, offer no "did you
mean", and its ``+key=`` hint for a key the schema does not have leads to a traceback
later. The check is structural only (which keys and presets exist); values are checked by
:func:`lunarexp.config.validate`. Light imports only: it runs before the heavy ones.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable, Sequence
from pathlib import Path

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import OverrideType
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf

from lunarexp.config.schema import Config
from lunarexp.config.validate import ConfigError

_OTHER_PRIMARY = {"--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp"}


class OverrideError(ConfigError):
    """An override names no key, group or preset of the config (one line, with the nearest
    valid names)."""


def _nearest(name: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, sorted(set(choices)), n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def override_args(argv: Sequence[str]) -> list[str] | None:
    """The override arguments (``key=value``) of a ``lunarexp`` command line, or None when
    the command composes another primary config (``--config-dir`` / ``--config-name``),
    whose keys this module does not know. Hydra's flags and their values hold no ``=``
    unless written ``--flag=value``."""
    if any(a.split("=", 1)[0] in _OTHER_PRIMARY for a in argv):
        return None
    return [a for a in argv if not a.startswith("-") and "=" in a]


def _presets(conf_dir: Path, group: str) -> list[str]:
    return sorted(p.stem for p in (conf_dir / group).glob("*.yaml"))


def _check_key(schema: DictConfig, key: str, adding: bool, groups: list[str]) -> bool:
    """Check ``key`` against the typed schema; True when it lies in an open mapping
    (``reward.weights``, ...), whose keys come from the presets."""
    node, path = schema, []
    parts = key.split(".")
    for i, part in enumerate(parts):
        if not isinstance(node, DictConfig):
            return False  # below a leaf or a list: a value matter, for validation
        if not dataclasses.is_dataclass(OmegaConf.get_type(node)):
            return True
        if part not in node:
            where = ".".join(path) or "the config"
            siblings = [".".join([*path, k]) for k in node]
            hint = _nearest(".".join([*path, part]), siblings + (groups if i == 0 else []))
            plus = (
                " (+ adds keys only inside open mappings such as reward.weights)" if adding else ""
            )
            raise OverrideError(f"{key}: {where} has no key {part!r}{hint}{plus}")
        node = node[part]
        path.append(part)
    return False


def _check_in_presets(keys: list[str], choices: list[str]) -> None:
    """Keys that change an open mapping must be in it once the chosen presets are composed
    (adding one takes ``+``)."""
    from lunarexp.config import compose

    composed = compose(choices, validate_config=False)
    for key in keys:
        node, path = composed, []
        for part in key.split("."):
            if not isinstance(node, DictConfig):
                break
            if part not in node:
                raise OverrideError(
                    f"{key}: {'.'.join(path)} has no key {part!r} in the chosen presets"
                    f"{_nearest(part, [str(k) for k in node])}; to add it write +{key}=..."
                )
            node, path = node[part], [*path, part]


def check_overrides(overrides: Sequence[str], conf_dir: Path) -> None:
    """Raise :class:`OverrideError` for the first override that names no key of the schema
    (``contact.zta=1``), no group (``contct=soft``) or no preset of its group
    (``contact=sfot``, each value of a sweep too). Hydra's own keys pass unchecked."""
    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(list(overrides))
    except HydraException:
        return  # a syntax error: Hydra's message points at the character
    schema = OmegaConf.structured(Config)
    groups = sorted(p.name for p in conf_dir.iterdir() if p.is_dir())
    open_keys: list[str] = []
    choices: list[str] = []
    for override in parsed:
        key = override.key_or_group
        if key.startswith("hydra") or override.type == OverrideType.DEL:
            continue
        if key in groups:
            if override.is_sweep_override():
                try:
                    values = list(override.sweep_string_iterator())
                except HydraException:
                    continue  # glob(...) and other sweeps resolved by Hydra itself
            else:
                values = [override.get_value_element_as_str()]
            presets = _presets(conf_dir, key)
            choices.append(f"{key}={values[0]}")
            for value in values:
                if value not in presets and value != "null":
                    raise OverrideError(
                        f"{key}={value}: no preset {value!r} in group {key} "
                        f"(choices: {', '.join(presets)}){_nearest(value, presets)}"
                    )
            continue
        adding = override.type in (OverrideType.ADD, OverrideType.FORCE_ADD)
        if _check_key(schema, key, adding, groups) and not adding:
            open_keys.append(key)
    if open_keys:
        _check_in_presets(open_keys, choices)
