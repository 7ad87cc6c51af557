"""A config key's role, declared once beside its schema field.

Most keys are plain: part of the run hash, read by training and by evaluation alike. The
few that are not say so in their field's metadata, ``field(..., metadata=role(...))``, and
every rule that treats them specially reads that declaration (:func:`keys_with`):

- ``UNHASHED``: where results go and how fast they are made, not what (the config hash,
  :func:`lunarexp.config.run_config`);
- ``HASHED_UNLESS_DEFAULT``: added after runs were recorded; left out of the hash while it
  holds its field default, so every earlier run keeps its hash;
- ``POLICY_INTERFACE``: what the policy sees and does; an evaluation may not change it
  (:mod:`lunarexp.evaluate.cross`);
- ``TRAINING_ONLY``: only training reads it; an evaluation override would change the
  evaluation's hash and nothing else (:mod:`lunarexp.evaluate.cross`);
- ``GRANULAR_ONLY``: only a granular run's training reads it; the rigid twin takes its
  scale preset's value (:func:`lunarexp.pipeline.twin_config`);
- ``SOIL_SPEED``: the speed draw of the commands, granular-only while
  ``env.cmd_speed_soil_only`` is true (the same twin rule).

A role on a section (a field holding a nested config) covers every key under it. ``why``
is the reason, in words a refusal can quote.
"""

from __future__ import annotations

import dataclasses
from typing import Any

UNHASHED = "unhashed"
HASHED_UNLESS_DEFAULT = "hashed_unless_default"
POLICY_INTERFACE = "policy_interface"
TRAINING_ONLY = "training_only"
GRANULAR_ONLY = "granular_only"
SOIL_SPEED = "soil_speed"
ROLES = (
    UNHASHED,
    HASHED_UNLESS_DEFAULT,
    POLICY_INTERFACE,
    TRAINING_ONLY,
    GRANULAR_ONLY,
    SOIL_SPEED,
)


def role(*roles: str, why: str = "") -> dict[str, Any]:
    """Field metadata declaring ``roles`` (and the reason) of one key or section."""
    unknown = set(roles) - set(ROLES)
    if unknown:
        raise ValueError(f"unknown config role(s) {sorted(unknown)}; known: {ROLES}")
    return {"roles": frozenset(roles), "why": why}


def keys_with(root: type, wanted: str) -> dict[str, str]:
    """Dotted key -> reason of every field under the dataclass ``root`` that declares the
    role ``wanted``, in declaration order (a section is one entry; its keys are not listed)."""
    if wanted not in ROLES:
        raise ValueError(f"unknown config role {wanted!r}; known: {ROLES}")
    found: dict[str, str] = {}
    _walk(root, "", wanted, found)
    return found


def field_default(root: type, key: str) -> Any:
    """The schema default of the dotted ``key`` under the dataclass ``root``."""
    cls = root
    *sections, leaf = key.split(".")
    for name in sections:
        cls = _section_class(_field(cls, name))
    f = _field(cls, leaf)
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def _walk(cls: type, prefix: str, wanted: str, found: dict[str, str]) -> None:
    for f in dataclasses.fields(cls):
        key = prefix + f.name
        if wanted in f.metadata.get("roles", ()):
            found[key] = f.metadata["why"]
            continue
        section = _section_class(f)
        if section is not None:
            _walk(section, key + ".", wanted, found)


def _section_class(f: dataclasses.Field) -> type | None:
    factory = f.default_factory
    if isinstance(factory, type) and dataclasses.is_dataclass(factory):
        return factory
    return None


def _field(cls: type | None, name: str) -> dataclasses.Field:
    if cls is None:
        raise KeyError(name)
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f
    raise KeyError(f"{cls.__name__} has no field {name!r}")
