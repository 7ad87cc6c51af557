"""The report compares the runs of one experiment family: a mixture is refused in one line
that names the filter selecting each family, a contact's variants are arms of their own, a
seed counts once, ``--config`` filters on the stored config, and smoke runs are never set
beside the publication. Records are built by ``record_of`` (conftest.py): slow traversals
of the hand record's samples, distances given per run."""

from __future__ import annotations

import json

import pytest

from lunarexp.cli.report import main
from lunarexp.cli.runs import main as runs_main
from lunarexp.report import MixedExperiments, build_report, parse_filter, published_tables
from lunarexp.report.cross import cross_rollouts
from lunarexp.report.experiments import run_keys
from lunarexp.report.figures import distribution_figures
from lunarexp.report.filters import ConfigMatch, FilterError, parse_config_match

RIGID = {"name": "rigid", "kind": "rigid"}
SOFT = {"name": "soft", "kind": "rft", "zeta": 2.08e5}


def config(contact: dict, seed: int, scale: str = "quick", **groups) -> dict:
    """A stored config with the groups the tests vary (terrain, reward, ...)."""
    return {
        "seed": seed,
        "contact": dict(contact),
        "scale": {"name": scale},
        "terrain": {"name": "perlin_gentle"},
        **groups,
    }


TWO_SCALES = [
    ("rigid", 0, config(RIGID, 0), [1.0, 3.0]),
    ("soft", 0, config(SOFT, 0), [2.0, 2.0]),
    ("rigid", 0, config(RIGID, 0, "smoke"), [5.0]),
    ("soft", 0, config(SOFT, 0, "smoke"), [6.0]),
]


def _table(report, name):
    return next(t for t in report.tables if t.name == name)


def test_two_scales_are_refused_in_one_line_that_names_each_filter(record_of, tmp_path, capsys):
    url, engine = record_of(TWO_SCALES)
    with pytest.raises(MixedExperiments) as refused:
        build_report(engine)
    message = str(refused.value)
    assert "\n" not in message and "2 experiment families" in message
    assert "--config scale.name=quick (2 runs)" in message
    assert "--config scale.name=smoke (2 runs)" in message

    assert main(["--db", url, "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    (refusal,) = [line for line in err.splitlines() if "experiment families" in line]
    assert "--config scale.name=quick" in refusal and "Traceback" not in err
    with pytest.raises(MixedExperiments):  # the cross-evaluation views refuse alike
        cross_rollouts(engine)


def test_config_filter_selects_one_family_and_the_tables_name_it(record_of, tmp_path, capsys):
    url, engine = record_of(TWO_SCALES)
    report = build_report(engine, parse_filter(None, ["scale.name=quick"]), gait=False)
    assert sorted(report.rollouts["run_id"].unique()) == [1, 2]
    slow = _table(report, "traversal_slow")
    assert "(rigid: 2, soft: 2 traversals)" in slow.title
    note = slow.notes[-1]
    assert note.startswith("Experiment family ") and "scale 'quick'" in note
    assert "rigid = experiment" in note and "(run 1; seed 0)" in note

    out = tmp_path / "o"
    assert main(["--db", url, "--out", str(out), "--no-plots", "--config", "scale.name=smoke"]) == 0
    text = (out / "traversal_slow.md").read_text()
    assert "(rigid: 1, soft: 1 traversals)" in text and "scale 'smoke'" in text
    assert sorted(
        cross_rollouts(engine, parse_filter(None, ["scale.name=smoke"]))["run_id"].unique()
    ) == [3, 4]


def test_terrain_and_reward_weights_are_other_families_and_their_filters_select_them(record_of):
    weights = {"scales": {"track_lin_vel": 1.0}}
    url, engine = record_of(
        [
            ("rigid", 0, config(RIGID, 0, reward=weights), [1.0]),
            ("soft", 0, config(SOFT, 0, reward=weights), [2.0]),
            ("rigid", 0, config(RIGID, 0, terrain={"name": "flat"}, reward=weights), [3.0]),
            ("rigid", 0, config(RIGID, 0, reward={"scales": {"track_lin_vel": 0.5}}), [4.0]),
        ]
    )
    with pytest.raises(MixedExperiments) as refused:
        build_report(engine)
    message = str(refused.value)
    assert "3 experiment families" in message and "terrain.name" in message
    # The pair (2 runs) needs both keys to be told apart; the others one each.
    pair = "--config terrain.name=perlin_gentle --config reward.scales.track_lin_vel=1.0"
    assert f"{pair} (2 runs)" in message
    assert "--config terrain.name=flat (1 run)" in message
    assert "--config reward.scales.track_lin_vel=0.5 (1 run)" in message
    report = build_report(
        engine,
        parse_filter(None, ["terrain.name=perlin_gentle", "reward.scales.track_lin_vel=1.0"]),
    )
    assert sorted(report.rollouts["run_id"].unique()) == [1, 2]


def test_a_zeta_variant_is_an_arm_of_its_own_beside_the_shared_rigid_twin(record_of):
    variant = {**SOFT, "zeta": 2.15e7}
    _, engine = record_of(
        [
            ("rigid", 0, config(RIGID, 0), [1.0, 3.0]),
            ("rigid", 1, config(RIGID, 1), [3.0, 5.0]),
            ("soft", 0, config(SOFT, 0), [0.0, 2.0]),
            ("soft", 1, config(SOFT, 1), [2.0, 4.0]),
            ("soft", 0, config(variant, 0), [6.0, 6.0]),
        ]
    )
    report = build_report(engine, gait=False)
    base, other = "soft [contact.zeta=208000]", "soft [contact.zeta=2.15e+07]"
    assert set(report.rollouts["contact"]) == {"rigid", base, other}
    title = _table(report, "traversal_slow").title
    assert all(f"{arm}: {n}" in title for arm, n in (("rigid", 4), (base, 4), (other, 2)))
    seeds = _table(report, "seeds").data
    distance = seeds[(seeds["metric"] == "distance_m") & seeds["n_seeds"].notna()].set_index(
        "contact"
    )
    # Per-run means: base 1 (seed 0) and 3 (seed 1); pooled with the variant's 6 it would
    # have been 3.33 over "3 seeds" with seed 0 twice.
    assert distance.loc[base, "n_seeds"] == 2 and distance.loc[base, "mean"] == pytest.approx(2.0)
    assert distance.loc[other, "n_seeds"] == 1 and distance.loc[other, "mean"] == 6.0
    assert distance.loc["rigid", "n_seeds"] == 2
    names = sorted(t.name for t in published_tables(report))
    assert names == ["published_soft_contact_zeta_208000", "published_soft_contact_zeta_2_15e_07"]


def test_the_rigid_control_is_an_arm_beside_its_twin_which_stays_the_reference(record_of):
    # The control trains the soil phase (900 iterations, read only by a soil phase) on
    # rigid ground from its twin, run 1.
    control = config(RIGID, 0, curriculum={"soil_phase_on_rigid": True}) | {
        "scale": {"name": "quick", "soft_iterations": 900}
    }
    _, engine = record_of(
        [
            ("rigid", 0, config(RIGID, 0), [1.0]),
            ("rigid", 0, control, [2.0]),
            ("soft", 0, config(SOFT, 0), [3.0]),
        ]
    )
    report = build_report(engine, gait=False)
    arm = "rigid [curriculum.soil_phase_on_rigid=true]"
    assert sorted(report.rollouts["contact"]) == ["rigid", arm, "soft"]
    columns = _table(report, "seeds").display.columns
    assert {f"rigid - {arm} [95 % CI]", "rigid - soft [95 % CI]"} <= set(columns)


def test_two_rigid_experiments_in_a_family_leave_no_reference_and_say_so(record_of):
    grippy = {**RIGID, "friction": {"static_range": [0.8, 1.0]}}
    _, engine = record_of(
        [
            ("rigid", 0, config(RIGID, 0), [1.0]),
            ("rigid", 0, config(grippy, 0), [2.0]),
            ("soft", 0, config(SOFT, 0), [3.0]),
        ]
    )
    report = build_report(engine, gait=False)
    seeds = _table(report, "seeds")
    assert not [c for c in seeds.display.columns if c.startswith("rigid - ")]
    assert any("rigid has 2 experiments here" in n for n in seeds.notes)
    assert published_tables(report) == []


def test_a_seed_run_twice_counts_once_the_newest(record_of):
    # Runs 1 and 2: one rigid experiment with seed 0 (the transfer iteration is read by a
    # granular run alone), so only run 2, the newest, counts.
    _, engine = record_of(
        [
            (
                "rigid",
                0,
                config(RIGID, 0) | {"scale": {"name": "quick", "transfer_iteration": 300}},
                [1.0, 3.0],
            ),
            (
                "rigid",
                0,
                config(RIGID, 0) | {"scale": {"name": "quick", "transfer_iteration": 600}},
                [5.0, 7.0],
            ),
            ("rigid", 1, config(RIGID, 1), [2.0, 4.0]),
            ("soft", 0, config(SOFT, 0), [2.0, 2.0]),
        ]
    )
    report = build_report(engine, gait=False)
    assert sorted(report.rollouts["run_id"].unique()) == [2, 3, 4]
    assert "(rigid: 4, soft: 2 traversals)" in _table(report, "traversal_slow").title
    seeds = _table(report, "seeds")
    rigid = seeds.data[(seeds.data["metric"] == "distance_m") & (seeds.data["contact"] == "rigid")]
    # Seed 0: run 2's mean 6; seed 1: 3. Mean 4.5, sd |6 - 3| / sqrt(2) = 2.12.
    assert rigid["n_seeds"].item() == 2 and rigid["mean"].item() == pytest.approx(4.5)
    assert rigid["sd"].item() == pytest.approx(3 / 2**0.5)
    assert any(n.startswith("Run 1 (rigid, seed 0) is left out: run 2") for n in seeds.notes)


def test_smoke_runs_are_never_set_beside_the_publication(record_of, tmp_path, capsys):
    url, engine = record_of(
        [
            ("rigid", 0, config(RIGID, 0, "smoke"), [1.0, 3.0]),
            ("soft", 0, config(SOFT, 0, "smoke"), [2.0, 2.0]),
        ]
    )
    report = build_report(engine, gait=False)
    assert published_tables(report) == []
    assert "scale 'smoke'" in report.selection.published_refusal
    (figure,) = distribution_figures(report.rollouts, report.selection.published_refusal)
    assert "Published means are not marked: scale 'smoke'" in figure.caption
    assert not [
        line for ax in figure.figure.axes for line in ax.lines if line.get_linestyle() == "--"
    ]

    assert main(["--db", url, "--out", str(tmp_path / "o"), "--published"]) == 1
    assert "--published: scale 'smoke' is not compared" in capsys.readouterr().err
    out = tmp_path / "page"
    assert main(["--db", url, "--out", str(out), "--html", "--no-plots"]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Not shown: scale &#x27;smoke&#x27;" in page and 'id="table-published_' not in page
    assert "Contact models rigid, soft; scale &#x27;smoke&#x27;" in page


@pytest.mark.parametrize(
    ("source", "stored", "matches"),
    [
        ("scale.name=quick", {"scale": {"name": "quick"}}, True),
        ("scale.name=quick", {"scale": {"name": "smoke"}}, False),
        ("scale.name=quick", {}, False),
        ("contact.zeta=2.15e7", {"contact": {"zeta": 21500000.0}}, True),
        ("scale.iterations=600", {"scale": {"iterations": 600.0}}, True),
        ("env.cmd_speed_soil_only=true", {"env": {"cmd_speed_soil_only": True}}, True),
        ("env.cmd_speed_soil_only=true", {"env": {"cmd_speed_soil_only": 1}}, False),
        ("terrain.name!=flat", {}, True),
        ("terrain.name!=flat", {"terrain": {"name": "flat"}}, False),
        ("scale.soft_iterations=null", {"scale": {"soft_iterations": None}}, True),
    ],
)
def test_config_condition_compares_decoded_values(source, stored, matches):
    assert parse_config_match(source).matches(stored) is matches


@pytest.mark.parametrize("value", ["quick", 2.15e7, "1", None, [0.3, 1.0], True])
def test_config_condition_text_reads_back_as_itself(value):
    match = ConfigMatch("a.b", value)
    assert parse_config_match(match.text) == match


@pytest.mark.parametrize(
    "source", ["scale.name", "=quick", "scale name=quick", "scale.name=", "scale..name=quick"]
)
def test_malformed_config_condition_is_refused(source, hand_db, tmp_path, capsys):
    with pytest.raises(FilterError, match="--config"):
        parse_config_match(source)
    assert main(["--db", hand_db[0], "--out", str(tmp_path), "--config", source]) == 2
    assert "--config" in capsys.readouterr().err


def test_run_listing_names_family_and_experiment_and_filters_on_config(record_of, capsys):
    url, _ = record_of(TWO_SCALES)
    assert runs_main(["--db", url, "--format", "json", "--config", "scale.name=smoke"]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    assert [r["id"] for r in runs] == [3, 4]
    assert runs[0]["family"] == runs[1]["family"] and runs[0]["experiment"] != runs[1]["experiment"]
    assert runs_main(["--db", url]) == 0
    assert "family" in capsys.readouterr().out.splitlines()[0]


# --- the pairing the pipeline makes: a soft run and its rigid twin ---------------------


@pytest.mark.parametrize(
    "overrides",
    [
        ["contact=soft", "scale=quick"],
        ["contact=soft", "scale=medium"],
        ["contact=soft", "scale=smoke"],
        ["contact=soft_report", "scale=quick"],
        ["contact=soft", "scale=quick", "contact.zeta=2.15e7", "scale.soft_iterations=900"],
        ["contact=rigid", "scale=quick", "curriculum.soil_phase_on_rigid=true"],
    ],
)
def test_a_soil_phase_config_and_its_rigid_twin_are_one_family_of_two_arms(overrides):
    from lunarexp.config import compose, to_container
    from lunarexp.pipeline import twin_config
    from lunarexp.report.experiments import arm_name

    soil = compose(overrides)
    twin = twin_config(soil)
    soil_family, soil_experiment = run_keys(str(soil.contact.name), to_container(soil))
    twin_family, twin_experiment = run_keys("rigid", to_container(twin))
    assert soil_family == twin_family and soil_experiment != twin_experiment
    assert arm_name("rigid", to_container(twin)) == "rigid"
    assert arm_name(str(soil.contact.name), to_container(soil)) != "rigid"


def test_a_rigid_run_at_another_scale_is_another_family():
    from lunarexp.config import compose, to_container

    quick, smoke = (compose(["contact=rigid", f"scale={s}"]) for s in ("quick", "smoke"))
    assert run_keys("rigid", to_container(quick))[0] != run_keys("rigid", to_container(smoke))[0]
