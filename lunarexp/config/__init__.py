"""Composition, validation and hashing of run configs.

``compose(overrides)`` gives code and tests the same config the ``lunarexp`` CLI builds:
the same ``conf/`` tree, the same typed schema, the same validation.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from lunarexp.config.schema import (
    HASH_OMITTED_AT_DEFAULT,
    RUN_IRRELEVANT_KEYS,
    Config,
    register_configs,
)
from lunarexp.config.validate import ConfigError, InputError, validate

__all__ = [
    "CONF_DIR",
    "Config",
    "ConfigError",
    "InputError",
    "compose",
    "config_hash",
    "hashable_config",
    "option_value",
    "quoted_override",
    "to_container",
    "validate",
]

#: The repository's conf/ tree (the package is installed editable from the repository).
CONF_DIR = Path(__file__).resolve().parents[2] / "conf"

register_configs()


def compose(overrides: list[str] | None = None, *, validate_config: bool = True) -> DictConfig:
    """Compose ``conf/config.yaml`` with Hydra overrides, e.g. ``["contact=soft", "seed=1"]``.

    Returns the resolved DictConfig (struct mode: unknown keys raise). Raises ConfigError
    for values the schema's types admit but the physics or the code does not.
    """
    if not CONF_DIR.is_dir():
        raise FileNotFoundError(f"lunarexp config directory not found: {CONF_DIR}")
    gh = GlobalHydra.instance()
    was_initialized = gh.is_initialized()
    if was_initialized:
        # Called from inside a Hydra app (e.g. to build a twin's config): compose there.
        cfg = hydra_compose(config_name="config", overrides=list(overrides or []))
    else:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides or []))
    cfg = finalize(cfg)
    if validate_config:
        validate(cfg)
    return cfg


def finalize(cfg: DictConfig) -> DictConfig:
    """Resolve interpolations and drop Hydra's own node, keeping struct mode."""
    container = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(container, dict)
    container.pop("hydra", None)
    container.pop("defaults", None)
    _params_as_floats(container)
    schema = OmegaConf.structured(Config)
    merged = OmegaConf.merge(schema, container)
    OmegaConf.set_struct(merged, True)
    return merged


def _params_as_floats(container: dict[str, Any]) -> None:
    """Reward-term parameters are numbers, but the schema types them ``Any`` (each term
    declares its own), so ``...overshoot_slope=3`` would stay an int and hash apart from
    ``3.0``: integers there become floats (bools stay, for validation to refuse)."""
    params = (container.get("reward") or {}).get("params") or {}
    for term_params in params.values():
        if isinstance(term_params, dict):
            for key, value in term_params.items():
                if isinstance(value, int) and not isinstance(value, bool):
                    term_params[key] = float(value)


def option_value(option) -> str:
    """The string value of a config choice (``contact.kind``, ``terrain.kind``, ...): the
    typed config holds enum members, a plain dict or a stored config their strings. The
    enums are ``str`` subclasses, but ``str()`` and f-strings of a member give
    ``"Kind.member"``, so code that needs the value asks here."""
    return str(getattr(option, "value", option))


def quoted_override(key: str, value: str) -> str:
    """The Hydra override ``key='value'``, quoted so that a value with commas, ``=``,
    spaces or quotes (a URL, a path) stays one string and is never read as a sweep."""
    escaped = str(value).replace("\\", "\\\\").replace("'", "\\'")
    return f"{key}='{escaped}'"


def to_container(cfg: DictConfig) -> dict[str, Any]:
    """Plain JSON-able dict of a config (enums as their values)."""
    container = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    assert isinstance(container, dict)
    container.pop("defaults", None)
    return container


def hashable_config(cfg: DictConfig | dict[str, Any]) -> dict[str, Any]:
    """The part of a config that determines a run's results (RUN_IRRELEVANT_KEYS removed,
    and the HASH_OMITTED_AT_DEFAULT keys that hold their default)."""
    d = to_container(cfg) if isinstance(cfg, DictConfig) else json.loads(json.dumps(cfg))
    for key in RUN_IRRELEVANT_KEYS:
        d.pop(key, None)
    for key, default in HASH_OMITTED_AT_DEFAULT.items():
        *parents, leaf = key.split(".")
        node = d
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and node.get(leaf, default) == default:
            node.pop(leaf, None)
    return d


def config_hash(cfg: DictConfig | dict[str, Any]) -> str:
    """sha256 hex of the canonical JSON of ``hashable_config(cfg)``."""
    blob = json.dumps(hashable_config(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()
