"""SQL of the report: a safe ``--where`` filter and the queries the tables are built from.

Every query reads ``rollouts ro JOIN runs r ON r.id = ro.run_id`` restricted to each run's
home evaluation (its policy on its own ground; ``evaluations.home``) and by one
:class:`Filter`, so a filter may name any (non-JSON) column of either table. The heavy
work, a pass over ``joint_samples``, is done once per rollout when it is written: its
partial sums ``(n, sum, sum of squares, max)`` are stored in ``rollout_moments``, which
:func:`rollout_power_partials` reads. The tables combine those partials by addition, so
they serve every grouping (contact x scenario, run x scenario, one rollout).

Units are those of the columns: N m, W, m, J; the per-step robot power is the sum over
the joints recorded at that step (12 for the report's robot).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import pandas as pd
from sqlalchemy import Boolean, Connection, text

from lunarexp.db.evaluations import home_evaluation_sql
from lunarexp.db.models import (
    SAMPLE_METRICS,  # noqa: F401  (re-exported: the docstrings name it)
    Rollout,
    Run,
)
from lunarexp.db.moments import MOMENT_COLUMNS, moments_sql, rollout_moments_sql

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
    """A ``--where`` filter that is not in the accepted subset of SQL."""


@dataclass(frozen=True)
class Filter:
    """A validated filter: SQL over the aliases ``r`` (runs) and ``ro`` (rollouts) with
    every literal bound as a parameter (``:w0``, ``:w1``, ...)."""

    sql: str = "1 = 1"
    params: dict[str, Any] = field(default_factory=dict)
    source: str = ""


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
                f"--where: character {source[pos]!r} at position {pos} is not allowed")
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


def parse_filter(source: str | None) -> Filter:
    """Validate a ``--where`` filter and turn it into SQL with bound literals.

    Accepted: columns of runs/rollouts (:data:`FILTER_COLUMNS`; ``index`` bare or
    quoted), numbers, 'strings' ('' escapes a quote), TRUE/FALSE, comparisons
    (= == != <> < <= > >=), [NOT] IN (literal, ...), IS [NOT] NULL, a boolean column on
    its own (``fell``), AND, OR, NOT and parentheses. Anything else — semicolons,
    comments, subqueries, function calls, unknown or ambiguous identifiers — raises
    :class:`FilterError` naming the offending token. None or blank: no filter.
    """
    if source is None or not source.strip():
        return Filter()
    parser = _Parser(source)
    sql = parser.parse()
    return Filter(sql=f"({sql})", params=parser.params, source=source)


def _selected(flt: Filter) -> str:
    # A run's rollouts on its own ground: other evaluations of its policy (another contact
    # model, soil, terrain) are not its results and would mix grounds in a table.
    return (f"FROM rollouts ro JOIN runs r ON r.id = ro.run_id "
            f"WHERE {home_evaluation_sql('ro')} AND {flt.sql}")


TRAVERSAL_COLUMNS = ("distance_m", "total_energy_j", "mcot", "tracking_error", "net_tracking_error",
                     "bottomed_fraction")
"""Per-traversal metric columns of ``rollouts`` that the tables summarise."""

OUTCOME_FLAGS = ("fell", "diverged")
"""Boolean columns of ``rollouts`` saying how a traversal ended early; the tables give the
fraction of traversals with each."""


def select_rollouts(conn: Connection, flt: Filter = Filter()) -> pd.DataFrame:
    """One row per selected traversal, with its run's contact and seed, ordered by
    contact, scenario, seed, run and index."""
    sql = f"""
        SELECT ro.id AS rollout_id, ro.run_id, r.contact, r.seed, ro.scenario,
               ro."index" AS traversal_index, ro.eval_seed, ro.dt_s, ro.duration_s,
               ro.distance_m, ro.mech_energy_j, ro.total_energy_j, ro.mcot,
               ro.tracking_error, ro.net_tracking_error, ro.fell, ro.diverged,
               ro.bottomed_fraction, ro.power_sampling
        {_selected(flt)}
        ORDER BY r.contact, ro.scenario, r.seed, ro.run_id, ro."index"
    """
    df = pd.read_sql(text(sql), conn, params=flt.params)
    for flag in OUTCOME_FLAGS:
        df[flag] = df[flag].astype("boolean")
    return df


def traversal_partials(conn: Connection, flt: Filter = Filter()) -> pd.DataFrame:
    """Per contact and scenario, ``<metric>_n/_s/_ss/_max`` of each per-traversal metric
    (:data:`TRAVERSAL_COLUMNS`, and :data:`OUTCOME_FLAGS` as 0/1; NULL, not recorded, is
    left out), plus ``traversals`` (row count)."""
    parts = [moments_sql(f"ro.{col}", col) for col in TRAVERSAL_COLUMNS]
    parts += [moments_sql(f"CASE WHEN ro.{f} THEN 1 WHEN NOT ro.{f} THEN 0 END", f)
              for f in OUTCOME_FLAGS]
    sql = f"""
        SELECT r.contact, ro.scenario, CAST(COUNT(*) AS BIGINT) AS traversals, {", ".join(parts)}
        {_selected(flt)}
        GROUP BY r.contact, ro.scenario
        ORDER BY r.contact, ro.scenario
    """
    return pd.read_sql(text(sql), conn, params=flt.params)


def rollout_power_partials(conn: Connection, flt: Filter = Filter()) -> pd.DataFrame:
    """Per selected rollout with joint samples, ``<metric>_n/_s/_ss/_max`` for
    :data:`SAMPLE_METRICS`, ordered by rollout.

    Read from ``rollout_moments``, written with each rollout; a selected rollout without
    a row there (one without joint samples, or written around the schema's back) is
    aggregated from ``joint_samples`` by the same definition (:mod:`lunarexp.db.moments`).
    """
    columns = ", ".join(f"m.{name}" for name in MOMENT_COLUMNS)
    stored = pd.read_sql(text(f"""
        SELECT m.rollout_id, {columns}
        FROM rollout_moments m
        WHERE m.rollout_id IN (SELECT ro.id {_selected(flt)})
        ORDER BY m.rollout_id
    """), conn, params=flt.params)
    missing = f"""
        SELECT ro.id {_selected(flt)}
        AND NOT EXISTS (SELECT 1 FROM rollout_moments m WHERE m.rollout_id = ro.id)
    """
    if not conn.execute(text(f"SELECT EXISTS ({missing})"), flt.params).scalar_one():
        return stored
    aggregated = pd.read_sql(text(rollout_moments_sql(missing)), conn, params=flt.params)
    if aggregated.empty:
        return stored
    if stored.empty:
        return aggregated.sort_values("rollout_id", ignore_index=True)
    return pd.concat([stored, aggregated]).sort_values("rollout_id", ignore_index=True)


def joint_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """The joint samples of one rollout, ordered by step and joint."""
    sql = """
        SELECT step, joint, joint_kind, torque_nm, qdot_rad_s, power_mech_w, power_loss_w
        FROM joint_samples WHERE rollout_id = :rid ORDER BY step, joint
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})


def robot_power_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """Per step of one rollout: ``mech_w`` and ``total_w``, W per robot (sums over joints)."""
    sql = """
        SELECT step, SUM(power_mech_w) AS mech_w, SUM(power_mech_w + power_loss_w) AS total_w
        FROM joint_samples WHERE rollout_id = :rid GROUP BY step ORDER BY step
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})


def foot_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """The foot samples of one rollout, ordered by step and foot."""
    sql = """
        SELECT step, foot, contact, normal_force_n, slip_speed_m_s, sinkage_m,
               foot_x_m, foot_y_m, foot_z_m
        FROM foot_samples WHERE rollout_id = :rid ORDER BY step, foot
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})
