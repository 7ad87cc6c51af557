"""What a report selects: the ``--where`` filter over runs and rollouts columns and the
``--config`` conditions on a run's stored config.

A :class:`Filter` is SQL over the aliases ``r`` (runs) and ``ro`` (rollouts) with every
literal bound, plus the config conditions (:class:`ConfigMatch`), which are evaluated on
the decoded config in Python (dialect-free: SQLite and PostgreSQL store the config
differently) and enter the SQL as the ids of the runs they keep
(:func:`lunarexp.report.queries.resolve_config`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from sqlalchemy import Boolean

from lunarexp.db.models import Rollout, Run

_EXCLUDED_COLUMNS = {"config", "package_versions", "machine"}  # JSON documents: not comparable
_RUN_COLUMNS = {c.name: c for c in Run.__table__.columns if c.name not in _EXCLUDED_COLUMNS}
_ROLLOUT_COLUMNS = {c.name: c for c in Rollout.__table__.columns}
_TABLE_ALIASES = {"runs": ("r", _RUN_COLUMNS), "rollouts": ("ro", _ROLLOUT_COLUMNS)}

FILTER_COLUMNS: tuple[str, ...] = tuple(
    sorted(set(_RUN_COLUMNS) ^ set(_ROLLOUT_COLUMNS))
    + sorted(f"{table}.{name}" for table, (_, cols) in _TABLE_ALIASES.items() for name in cols)
)
"""Identifiers a ``--where`` filter may use: every unambiguous column name bare, and every
column qualified by its table (``runs.id``, ``rollouts.created_at``)."""


class FilterError(ValueError):
    """A ``--where`` filter that is not in the accepted subset of SQL, or a malformed
    ``--config`` condition."""


_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*")


@dataclass(frozen=True)
class ConfigMatch:
    """One ``--config`` condition: the stored config's value at the dotted ``key``
    equals ``value`` (or, ``negate``, does not: a config without the key then matches).
    Numbers compare as numbers (``2.15e7`` matches ``21500000.0``), everything else as
    decoded JSON."""

    key: str
    value: Any
    negate: bool = False

    def matches(self, config: Mapping[str, Any]) -> bool:
        found, value = config_value(config, self.key)
        return (found and _same(value, self.value)) != self.negate

    @property
    def text(self) -> str:
        """The condition as the option takes it (``scale.name=quick``)."""
        return f"{self.key}{'!=' if self.negate else '='}{config_literal(self.value)}"


def config_value(config: Mapping[str, Any], key: str) -> tuple[bool, Any]:
    """(found, value) of the dotted ``key`` in a nested config."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    return True, node


def config_literal(value: Any) -> str:
    """``value`` as a ``--config`` value that :func:`parse_config_match` reads back: a
    string as itself unless it would read as JSON (``"1"``, ``"true"``), anything else
    as JSON."""
    if isinstance(value, str):
        try:
            json.loads(value)
        except ValueError:
            return value
    return json.dumps(value)


def _same(a: Any, b: Any) -> bool:
    def number(x: Any) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool)

    if number(a) and number(b):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def parse_config_match(source: str) -> ConfigMatch:
    """``KEY=VALUE`` or ``KEY!=VALUE`` with a dotted config key (``scale.name``,
    ``contact.zeta``); VALUE is read as JSON (``2.15e7``, ``true``, ``null``, ``[1, 2]``,
    ``"1"``) and, where it is not JSON, as the string it is (``quick``). Raises
    :class:`FilterError` for anything else."""
    key, op, raw = source.partition("=")
    negate = key.endswith("!")
    key = key.removesuffix("!").strip()
    if not op or not _KEY.fullmatch(key) or not raw.strip():
        raise FilterError(
            f"--config {source!r}: expected KEY=VALUE or KEY!=VALUE with a dotted "
            "config key, e.g. scale.name=quick or contact.zeta=2.15e7"
        )
    try:
        value = json.loads(raw)
    except ValueError:
        value = raw.strip()
    return ConfigMatch(key, value, negate)


@dataclass(frozen=True)
class Filter:
    """A validated filter: SQL over the aliases ``r`` (runs) and ``ro`` (rollouts) with
    every literal bound as a parameter (``:w0``, ``:w1``, ...), and the ``--config``
    conditions, which :func:`lunarexp.report.queries.resolve_config` turns into a run-id
    restriction of ``sql`` (``resolved``); the queries resolve a filter before using it."""

    sql: str = "1 = 1"
    params: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    """The ``--where`` text ("" for none)."""
    config: tuple[ConfigMatch, ...] = ()
    resolved: bool = False
    """``config`` is in ``sql`` (as the ids of the runs it keeps)."""

    def restricted(self, run_ids: Iterable[int]) -> Filter:
        """This filter, also requiring one of ``run_ids`` (ints, written into the SQL)."""
        ids = sorted({int(i) for i in run_ids})
        clause = f"r.id IN ({', '.join(map(str, ids))})" if ids else "1 = 0"
        return replace(self, sql=f"({self.sql} AND {clause})")

    @property
    def description(self) -> str:
        """The filter as the user gave it: ``--where`` text and ``--config`` conditions
        ("" for none)."""
        return " AND ".join(
            [*([self.source] if self.source else []), *(f"config {c.text}" for c in self.config)]
        )


_TOKEN = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<comment>--|/\*)
  | (?P<number>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<string>'(?:[^']|'')*')
  | (?P<quoted>"[^"]*")
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*(?:\.(?:[A-Za-z_][A-Za-z_0-9]*|"[^"]*"))?)
  | (?P<op><=|>=|<>|!=|==|=|<|>)
  | (?P<punct>[(),-])
    """,
    re.VERBOSE,
)
_KEYWORDS = {"AND", "OR", "NOT", "IN", "IS", "NULL", "TRUE", "FALSE"}


@dataclass(frozen=True)
class _Token:
    kind: str  # name, keyword, number, string, op, punct
    text: str
    pos: int


def _tokenize(source: str) -> list[_Token]:
    tokens: list[_Token] = []
    pos = 0
    while pos < len(source):
        match = _TOKEN.match(source, pos)
        if match is None:
            raise FilterError(
                f"--where: character {source[pos]!r} at position {pos} is not allowed"
            )
        kind, value = match.lastgroup, match.group()
        if kind == "comment":
            raise FilterError(f"--where: comments ({value!r} at position {pos}) are not allowed")
        if kind == "name" and value.upper() in _KEYWORDS:
            tokens.append(_Token("keyword", value.upper(), pos))
        elif kind == "quoted":
            tokens.append(_Token("name", value, pos))
        elif kind != "ws":
            tokens.append(_Token(kind, value, pos))
        pos = match.end()
    return tokens


def _unquote(name: str) -> str:
    return name[1:-1] if name.startswith('"') and name.endswith('"') else name


class _Parser:
    """Recursive descent over the accepted subset, emitting SQL with bound literals::

    expr      := and_expr (OR and_expr)*
    and_expr  := not_expr (AND not_expr)*
    not_expr  := NOT not_expr | '(' expr ')' | predicate
    predicate := operand cmp operand | operand [NOT] IN '(' literal (',' literal)* ')'
               | operand IS [NOT] NULL | boolean_column
    operand   := column | literal;  literal := ['-'] number | string | TRUE | FALSE
    """

    def __init__(self, source: str) -> None:
        self.source = source
        self.tokens = _tokenize(source)
        self.i = 0
        self.params: dict[str, Any] = {}

    def parse(self) -> str:
        if not self.tokens:
            raise FilterError("--where: empty filter")
        sql = self._expr()
        if self.i < len(self.tokens):
            self._fail(self.tokens[self.i], "unexpected")
        return sql

    def _peek(self) -> _Token | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def _next(self) -> _Token:
        token = self._peek()
        if token is None:
            raise FilterError(f"--where: {self.source!r} ends early")
        self.i += 1
        return token

    def _accept(self, kind: str, text_: str) -> bool:
        token = self._peek()
        if token is not None and token.kind == kind and token.text == text_:
            self.i += 1
            return True
        return False

    def _expect(self, kind: str, text_: str) -> None:
        token = self._next()
        if token.kind != kind or token.text != text_:
            self._fail(token, f"expected {text_!r}, found")

    def _fail(self, token: _Token, why: str) -> None:
        raise FilterError(f"--where: {why} token {token.text!r} at position {token.pos}")

    def _expr(self) -> str:
        parts = [self._and()]
        while self._accept("keyword", "OR"):
            parts.append(self._and())
        return " OR ".join(parts)

    def _and(self) -> str:
        parts = [self._not()]
        while self._accept("keyword", "AND"):
            parts.append(self._not())
        return " AND ".join(parts)

    def _not(self) -> str:
        if self._accept("keyword", "NOT"):
            return f"NOT {self._not()}"
        token = self._peek()
        if token is not None and token.kind == "punct" and token.text == "(":
            self.i += 1
            inner = self._expr()
            self._expect("punct", ")")
            return f"({inner})"
        return self._predicate()

    def _predicate(self) -> str:
        left, column = self._operand()
        token = self._peek()
        if token is not None and token.kind == "op":
            self.i += 1
            op = {"==": "=", "!=": "<>"}.get(token.text, token.text)
            right, _ = self._operand()
            return f"{left} {op} {right}"
        negate = self._accept("keyword", "NOT")
        if self._accept("keyword", "IN"):
            self._expect("punct", "(")
            items = [self._literal(self._next())]
            while self._accept("punct", ","):
                items.append(self._literal(self._next()))
            self._expect("punct", ")")
            return f"{left} {'NOT IN' if negate else 'IN'} ({', '.join(items)})"
        if negate:
            self._fail(self.tokens[self.i - 1], "expected IN after")
        if self._accept("keyword", "IS"):
            negate = self._accept("keyword", "NOT")
            self._expect("keyword", "NULL")
            return f"{left} IS {'NOT ' if negate else ''}NULL"
        if column is not None and isinstance(column.type, Boolean):
            return f"{left} = {self._bind(True)}"
        if token is None:
            raise FilterError(f"--where: {self.source!r} ends early")
        self._fail(token, "expected a comparison, IN or IS NULL, found")
        raise AssertionError("unreachable")

    def _operand(self) -> tuple[str, Any]:
        token = self._next()
        if token.kind == "name":
            return self._column(token)
        return self._literal(token), None

    def _literal(self, token: _Token) -> str:
        if token.kind == "punct" and token.text == "-":
            number = self._next()
            if number.kind != "number":
                self._fail(number, "expected a number after '-', found")
            return self._bind(-_number(number.text))
        if token.kind == "number":
            return self._bind(_number(token.text))
        if token.kind == "string":
            return self._bind(token.text[1:-1].replace("''", "'"))
        if token.kind == "keyword" and token.text in ("TRUE", "FALSE"):
            return self._bind(token.text == "TRUE")
        if token.kind == "keyword" and token.text == "NULL":
            self._fail(token, "use IS NULL / IS NOT NULL instead of comparing with")
        self._fail(token, "expected a column or a literal, found")
        raise AssertionError("unreachable")

    def _column(self, token: _Token) -> tuple[str, Any]:
        following = self._peek()
        if following is not None and following.kind == "punct" and following.text == "(":
            self._fail(token, "function calls are not allowed:")
        table, _, name = token.text.rpartition(".")
        name = _unquote(name)
        if table:
            if table not in _TABLE_ALIASES or name not in _TABLE_ALIASES[table][1]:
                self._fail(token, "unknown column")
            alias, columns = _TABLE_ALIASES[table]
            return f'{alias}."{name}"', columns[name]
        in_runs, in_rollouts = name in _RUN_COLUMNS, name in _ROLLOUT_COLUMNS
        if in_runs and in_rollouts:
            raise FilterError(
                f"--where: column {name!r} (position {token.pos}) is in both runs and "
                f"rollouts; write runs.{name} or rollouts.{name}"
            )
        if not (in_runs or in_rollouts):
            raise FilterError(
                f"--where: unknown identifier {token.text!r} at position {token.pos}; "
                f"allowed columns: {', '.join(FILTER_COLUMNS)}"
            )
        alias, columns = ("r", _RUN_COLUMNS) if in_runs else ("ro", _ROLLOUT_COLUMNS)
        return f'{alias}."{name}"', columns[name]

    def _bind(self, value: Any) -> str:
        key = f"w{len(self.params)}"
        self.params[key] = value
        return f":{key}"


def _number(text_: str) -> int | float:
    return float(text_) if any(ch in text_ for ch in ".eE") else int(text_)


def parse_filter(source: str | None, config: Iterable[str] = ()) -> Filter:
    """Validate a ``--where`` filter and turn it into SQL with bound literals, with the
    ``--config`` conditions ``config`` (:func:`parse_config_match`; all must hold).

    Accepted: columns of runs/rollouts (:data:`FILTER_COLUMNS`; ``index`` bare or
    quoted), numbers, 'strings' ('' escapes a quote), TRUE/FALSE, comparisons
    (= == != <> < <= > >=), [NOT] IN (literal, ...), IS [NOT] NULL, a boolean column on
    its own (``fell``), AND, OR, NOT and parentheses. Anything else — semicolons,
    comments, subqueries, function calls, unknown or ambiguous identifiers — raises
    :class:`FilterError` naming the offending token. None or blank: no filter.
    """
    matches = tuple(parse_config_match(c) for c in config)
    if source is None or not source.strip():
        return Filter(config=matches)
    parser = _Parser(source)
    sql = parser.parse()
    return Filter(sql=f"({sql})", params=parser.params, source=source, config=matches)
