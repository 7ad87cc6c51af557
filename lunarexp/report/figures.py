"""Report figures from the database: paired traces, footfall, distributions, training.

Every figure is a :class:`ReportFigure`: a file stem, a caption that says what was
plotted (runs, traversal, window, sampling) and the matplotlib Figure. The HTML page
(:mod:`lunarexp.report.html`) embeds them; :func:`write_figures` saves them as
``<name>.png``.

Traces compare a *paired traversal*: the same scenario, seed and traversal index under
each contact model. Evaluation commands and terrain are drawn from the run seed and the
index, so a rigid run and its soft twin of one seed walk the same course. They show a
window of a few strides (:data:`DEFAULT_WINDOW_S`) where the stride periods vary least
(:func:`lunarexp.analysis.steady.steady_window`), the same window for every contact.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from PIL import Image
from sqlalchemy import Connection, text

from lunarexp.analysis.plots import (
    PNG_DPI,
    plot_footfall_stack,
    plot_joints_by_leg,
    plot_metric_overlay,
    plot_reward_terms,
    plot_training_curves,
)
from lunarexp.analysis.steady import Window, steady_window
from lunarexp.report.published import PUBLISHED_SCENARIOS, published_means
from lunarexp.report.queries import foot_series, joint_series
from lunarexp.report.runs import reward_term_curves, training_curves
from lunarexp.report.tables import (
    METRIC_LABELS,
    contact_order,
    rollout_gait,
    rollout_stance,
    scenario_order,
)
from lunarexp.robot.model import JOINT_NAMES, LEGS

DISTRIBUTION_METRICS = ("total_energy_j", "mcot", "distance_m")
DEFAULT_WINDOW_S = 4.0
"""Length of the trace window, s: a few strides of the report's gaits."""
WINDOW_SKIP_S = 2.0
"""The trace window starts no earlier than this, s (getting under way is not the gait)."""
PNG_COLORS = 64
"""Palette size of the report's PNGs."""
TRAINING_QUANTITIES = {
    "mean_reward": "mean episode reward",
    "mean_episode_length": "mean episode length (steps)",
    "terrain_difficulty": "terrain difficulty (0-1)",
    "action_std": "action noise std (-)",
}


@dataclass
class ReportFigure:
    """One figure of the report."""

    name: str
    """File stem: what and which (``torque_slow_seed0_index3``)."""
    caption: str
    figure: Figure
    kind: str
    """``traces``, ``distributions`` or ``training``: where the page shows it."""
    _png: bytes | None = field(default=None, init=False, repr=False)

    def png(self) -> bytes:
        """The figure as a PNG of at most :data:`PNG_COLORS` colours (line plots lose
        nothing visible; a page of them is about a quarter of the size), encoded once."""
        if self._png is None:
            self._png = self._encode()
        return self._png

    def _encode(self) -> bytes:
        buffer = io.BytesIO()
        self.figure.savefig(buffer, format="png", dpi=PNG_DPI)
        image = (
            Image.open(buffer)
            .convert("RGB")
            .quantize(colors=PNG_COLORS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        )
        out = io.BytesIO()
        image.save(out, format="PNG", optimize=True)
        return out.getvalue()

    def save(self, out_dir: Path) -> Path:
        path = out_dir / f"{self.name}.png"
        path.write_bytes(self.png())
        return path


@dataclass
class Traces:
    """What one rollout contributes to the trace figures, indexed by sample step."""

    rollout: pd.Series
    torque_nm: pd.DataFrame
    """step x joint."""
    power_w: pd.DataFrame
    """step x joint: mechanical power plus losses, W."""
    robot_mech_w: pd.Series
    robot_total_w: pd.Series
    stance: pd.DataFrame | None
    """step x leg, bool; None without foot samples of every foot."""
    gait: dict | None
    power_sampling: str | None

    @property
    def label(self) -> str:
        return f"{self.rollout['contact']} (run {self.rollout['run_id']})"


def paired_traversals(
    rollouts: pd.DataFrame, rollout_ids: list[int] | None = None
) -> list[pd.DataFrame]:
    """Traversals to trace, each as one row per contact model (reference contact first)
    sharing scenario, seed and index (the lowest run id per contact).

    With ``rollout_ids``: the traversal of each named rollout (that rollout for its own
    contact). Without: one per scenario, the lowest (seed, index) that no contact fell or
    diverged in, preferring traversals every contact model has.
    """
    keys = ["scenario", "seed", "traversal_index"]
    frame = rollouts.sort_values(["run_id", "rollout_id"])
    if rollout_ids:
        chosen = frame[frame["rollout_id"].isin(rollout_ids)]
        wanted = list(dict.fromkeys(map(tuple, chosen[keys].to_numpy().tolist())))
    else:
        n_contacts = frame["contact"].nunique()
        ended = frame["fell"].fillna(False).astype(bool) | frame["diverged"].fillna(False).astype(
            bool
        )
        summary = (
            frame.assign(ended=ended)
            .groupby(keys)
            .agg(contacts=("contact", "nunique"), ended=("ended", "any"))
            .reset_index()
        )
        summary["incomplete"] = summary["contacts"] < n_contacts
        best = (
            summary.sort_values(["incomplete", "ended", "seed", "traversal_index"])
            .groupby("scenario")
            .head(1)
        )
        order = scenario_order(frame["scenario"])
        wanted = sorted(map(tuple, best[keys].to_numpy().tolist()), key=lambda k: order.index(k[0]))
    pairs = []
    for key in wanted:
        rows = frame[(frame[keys] == pd.Series(key, index=keys)).all(axis=1)]
        if rollout_ids:
            named = rows[rows["rollout_id"].isin(rollout_ids)]
            rows = pd.concat([named, rows[~rows["contact"].isin(named["contact"])]])
        rows = rows.drop_duplicates("contact")
        order = contact_order(rows["contact"])
        pairs.append(rows.set_index("contact").loc[order].reset_index())
    return pairs


def load_traces(conn: Connection, rollout: pd.Series) -> Traces:
    """Joint, robot and foot traces of one rollout (a row of ``select_rollouts``)."""
    rid = int(rollout["rollout_id"])
    joints = joint_series(conn, rid)
    order = [n for n in JOINT_NAMES if n in set(joints["joint"])]
    joints = joints[joints["joint"].isin(order)]
    torque = joints.pivot(index="step", columns="joint", values="torque_nm").reindex(columns=order)
    total = joints.assign(total_w=joints["power_mech_w"] + joints["power_loss_w"])
    power = total.pivot(index="step", columns="joint", values="total_w").reindex(columns=order)
    by_step = total.groupby("step")
    feet = foot_series(conn, rid)
    sampling = conn.execute(
        text("SELECT power_sampling FROM rollouts WHERE id = :rid"), {"rid": rid}
    ).scalar_one_or_none()
    return Traces(
        rollout=rollout,
        torque_nm=torque,
        power_w=power,
        robot_mech_w=by_step["power_mech_w"].sum(min_count=1),
        robot_total_w=by_step["total_w"].sum(min_count=1),
        stance=rollout_stance(feet, float(rollout["dt_s"])),
        gait=rollout_gait(feet, float(rollout["dt_s"])),
        power_sampling=sampling,
    )


def shared_window(traces: list[Traces], window_s: float = DEFAULT_WINDOW_S) -> Window:
    """The steady window of a paired traversal (steps), one for all its contact models."""
    dt_s = float(traces[0].rollout["dt_s"])
    stances = [t.stance.to_numpy() for t in traces if t.stance is not None]
    if stances:
        return steady_window(stances, dt_s, window_s, WINDOW_SKIP_S)
    n_steps = min(len(t.torque_nm) for t in traces)
    width = min(int(round(window_s / dt_s)), n_steps)
    start = min(int(round(WINDOW_SKIP_S / dt_s)), n_steps - width)
    return Window(start, start + width, ())


def trace_figures(
    conn: Connection, pair: pd.DataFrame, window_s: float = DEFAULT_WINDOW_S
) -> list[ReportFigure]:
    """Torque, power and footfall figures of one paired traversal (:func:`paired_traversals`)."""
    traces = [load_traces(conn, row) for _, row in pair.iterrows()]
    window = shared_window(traces, window_s)
    first = pair.iloc[0]
    dt_s = float(first["dt_s"])
    scenario, seed, index = first["scenario"], int(first["seed"]), int(first["traversal_index"])
    stem = f"{scenario}_seed{seed}_index{index}"
    what = f"scenario '{scenario}', seed {seed}, traversal {index}; left to right: " + ", ".join(
        t.label for t in traces
    )
    where = _window_text(window, dt_s, traces)
    figures = []
    with_joints = [t for t in traces if not t.torque_nm.empty]
    if with_joints:
        names = list(with_joints[0].torque_nm.columns)
        rate = f"Joint samples every {dt_s:g} s ({1.0 / dt_s:g} Hz)"
        torque = {t.label: _cut(t.torque_nm, window, dt_s, names) for t in with_joints}
        figures.append(
            ReportFigure(
                f"torque_{stem}",
                f"Joint torque per leg (yaw red, pitch blue, knee green), {what}. {where} {rate}, "
                f"torque read at the end of each control step.",
                plot_joints_by_leg(
                    torque,
                    names,
                    "torque (N m)",
                    title=f"Joint torque, {scenario}, seed {seed}, traversal {index}",
                ),
                "traces",
            )
        )
        power = {t.label: _cut(t.power_w, window, dt_s, names) for t in with_joints}
        robot = {
            t.label: (
                _cut(t.robot_mech_w.to_frame(), window, dt_s)[1][:, 0],
                _cut(t.robot_total_w.to_frame(), window, dt_s)[1][:, 0],
            )
            for t in with_joints
        }
        figures.append(
            ReportFigure(
                f"power_{stem}",
                f"Power, {what}. Top row: per robot, mechanical (blue, sum over joints of "
                f"max(tau qdot, 0)) and total (red, mechanical plus drive losses); below: each "
                f"joint's total power per leg. {where} {rate}, "
                f"power {_sampling_text(with_joints)}.",
                plot_joints_by_leg(
                    power,
                    names,
                    "power (W)",
                    robot_power=robot,
                    title=f"Power, {scenario}, seed {seed}, traversal {index}",
                ),
                "traces",
            )
        )
    with_feet = [t for t in traces if t.stance is not None]
    if with_feet:
        rows = {}
        for t in with_feet:
            steps, flags = _cut(t.stance, window, dt_s)
            gait = t.gait or {}
            duty = gait.get("duty_factor", float("nan"))
            label = f"{t.label}: duty factor {duty:.2f}, {gait.get('gait', 'n/a')}"
            rows[label] = (steps, flags.astype(bool))
        figures.append(
            ReportFigure(
                f"footfall_{stem}",
                f"Footfall (bar = stance), {what.replace('left to right', 'top to bottom')}. "
                f"Duty factor and gait class in each title are over the whole traversal, as in "
                f"the gait table. {where}",
                plot_footfall_stack(
                    rows, feet=LEGS, title=f"Footfall, {scenario}, seed {seed}, traversal {index}"
                ),
                "traces",
            )
        )
    return figures


def distribution_figures(
    rollouts: pd.DataFrame, published_refusal: str | None = None
) -> list[ReportFigure]:
    """Per scenario: the per-traversal metrics of :data:`DISTRIBUTION_METRICS`, contact
    models overlaid, published means marked where the traversals match the publication's
    length (or the metric does not depend on it), and never with a ``published_refusal``
    (:attr:`lunarexp.report.Selection.published_refusal`: a smoke run's numbers are not
    set beside the publication's)."""
    figures = []
    for scenario in scenario_order(rollouts["scenario"]):
        grp = rollouts[rollouts["scenario"] == scenario]
        metrics = {
            m: METRIC_LABELS.get(m, m)
            for m in DISTRIBUTION_METRICS
            if np.isfinite(grp[m].astype(float)).any()
        }
        if not metrics:
            continue
        duration_s = float(grp["duration_s"].astype(float).median())
        published = PUBLISHED_SCENARIOS.get(scenario)
        comparable = (
            published is not None
            and abs(duration_s - published.duration_s) <= 0.05 * published.duration_s
        )
        marks = {
            m: published_means(scenario, m)
            for m in metrics
            if (comparable or m == "mcot") and published_refusal is None
        }
        counts = ", ".join(f"{n} {c}" for c, n in grp["contact"].value_counts().items())
        note, dashed = "", " dashed lines the published means (100 traversals per contact model)."
        if published_refusal is not None:
            note, dashed = f" Published means are not marked: {published_refusal}.", ""
        elif published is not None and not comparable:
            note = (
                f" Published means are marked for MCOT only: these traversals last "
                f"{duration_s:g} s, the publication's {published.duration_s:g} s, so "
                f"energy and distance are not comparable."
            )
        elif published is None:
            note = " The publication has no such scenario."
        figures.append(
            ReportFigure(
                f"distributions_{scenario}",
                f"Per-traversal metrics, scenario '{scenario}' ({counts} traversals of "
                f"{duration_s:g} s, runs {', '.join(map(str, sorted(grp['run_id'].unique())))}): "
                f"histograms per contact model on shared bins; solid lines are the means "
                f"here{';' + dashed if dashed else '.'}{note}",
                plot_metric_overlay(
                    grp,
                    metrics,
                    by="contact",
                    marks=marks,
                    title=f"Per-traversal metrics, scenario '{scenario}'",
                ),
                "distributions",
            )
        )
    return figures


def training_figures(conn: Connection, runs: pd.DataFrame) -> list[ReportFigure]:
    """Training curves and per-term rewards of ``runs`` (rows with id, contact, seed,
    parent_run_id); nothing for runs without training rows."""
    ids = [int(i) for i in runs["id"]]
    labels = runs.assign(run_label=[f"run {r.id} (seed {r.seed})" for r in runs.itertuples()])
    labels = labels.rename(columns={"id": "run_id"})[["run_id", "contact", "run_label"]]
    curves = training_curves(conn, ids).merge(labels, on="run_id")
    figures = []
    if curves.empty:
        return figures
    which = _runs_text(runs[runs["id"].isin(curves["run_id"])])
    figures.append(
        ReportFigure(
            "training_curves",
            f"Training per PPO iteration of {which}: mean reward and length (control steps) of "
            f"the last 100 finished episodes, the terrain curriculum's difficulty, and the "
            f"policy's exploration noise (standard deviation of its Gaussian actions, mean over "
            f"the 12; evaluation acts on the mean action, without it). Columns are contact "
            f"models; a soft run's curve starts where it took over its rigid twin's policy.",
            plot_training_curves(
                curves, TRAINING_QUANTITIES, by="contact", line="run_label", title="Training curves"
            ),
            "training",
        )
    )
    terms = reward_term_curves(conn, ids).merge(labels, on="run_id")
    if not terms.empty:
        figures.append(
            ReportFigure(
                "training_reward_terms",
                f"Reward terms per PPO iteration of {which}: each term's weighted value "
                f"(curriculum factor and control period included) per control step, mean over "
                f"environments and the iteration's steps; one line per run, coloured by "
                "contact model.",
                plot_reward_terms(terms, by="contact", line="run_label", title="Reward terms"),
                "training",
            )
        )
    return figures


def report_figures(
    conn: Connection,
    rollouts: pd.DataFrame,
    runs: pd.DataFrame | None = None,
    rollout_ids: list[int] | None = None,
    window_s: float = DEFAULT_WINDOW_S,
    published_refusal: str | None = None,
) -> list[ReportFigure]:
    """Every figure: traces of the paired traversals, distributions (published means
    marked unless ``published_refusal``), and the training of ``runs`` (a
    :func:`lunarexp.report.runs.run_listing`; none when not given)."""
    figures = []
    for pair in paired_traversals(rollouts, rollout_ids):
        figures += trace_figures(conn, pair, window_s)
    figures += distribution_figures(rollouts, published_refusal)
    if runs is not None and not runs.empty:
        figures += training_figures(conn, runs)
    return figures


def write_figures(
    conn: Connection,
    rollouts: pd.DataFrame,
    out_dir: Path,
    rollout_ids: list[int] | None = None,
    runs: pd.DataFrame | None = None,
    window_s: float = DEFAULT_WINDOW_S,
    published_refusal: str | None = None,
) -> list[Path]:
    """:func:`report_figures` as PNGs in ``out_dir``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        f.save(out_dir)
        for f in report_figures(conn, rollouts, runs, rollout_ids, window_s, published_refusal)
    ]


def _cut(
    frame: pd.DataFrame, window: Window, dt_s: float, columns: list[str] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, values) of the rows of ``frame`` (indexed by step) inside ``window``."""
    inside = frame[(frame.index >= window.start_step) & (frame.index < window.stop_step)]
    if columns is not None:
        inside = inside.reindex(columns=columns)
    return inside.index.to_numpy() * dt_s, inside.to_numpy()


def _window_text(window: Window, dt_s: float, traces: list[Traces]) -> str:
    lengths = ", ".join(
        f"{t.rollout['contact']} {float(t.rollout['duration_s']):g} s"
        + (" (fell)" if _flag(t.rollout["fell"]) else "")
        + (" (diverged)" if _flag(t.rollout["diverged"]) else "")
        for t in traces
    )
    text_ = (
        f"Window {window.start_s(dt_s):.2f}-{window.stop_s(dt_s):.2f} s of the traversal "
        f"({lengths})"
    )
    sds = [sd for sd in window.stride_period_sd_s]
    if sds and all(np.isfinite(sds)):
        spread = ", ".join(
            f"{t.rollout['contact']} {sd:.3f} s"
            for t, sd in zip([t for t in traces if t.stance is not None], sds, strict=True)
        )
        text_ += (
            f", where stride periods vary least after the first {WINDOW_SKIP_S:g} s "
            f"(sd of stride period: {spread})."
        )
    else:
        text_ += ": too few strides to look for a steadier window."
    return text_


def _sampling_text(traces: list[Traces]) -> str:
    """How the power columns were read (``rollouts.power_sampling``; NULL: step end)."""
    how = {
        "physics": "as interval means over the physics substeps of each control step",
        "step_end": "read at the end of each control step",
    }
    kinds = {t.power_sampling or "step_end" for t in traces}
    if len(kinds) == 1:
        return how.get(kinds.pop(), "sampled as recorded")
    return "; ".join(
        f"{t.rollout['contact']} {how.get(t.power_sampling or 'step_end', t.power_sampling)}"
        for t in traces
    )


def _runs_text(runs: pd.DataFrame) -> str:
    parts = []
    for r in runs.itertuples():
        parent = "" if pd.isna(r.parent_run_id) else f", from run {int(r.parent_run_id)}"
        parts.append(f"run {r.id} ({r.contact}, seed {r.seed}{parent})")
    return ", ".join(parts)


def _flag(value) -> bool:
    return bool(value) if value is not None and not pd.isna(value) else False
