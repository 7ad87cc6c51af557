"""Which job of a sweep waits in the queue for which (lunarexp.sweep_twins)."""

from __future__ import annotations

from lunarexp.config import compose
from lunarexp.sweep_twins import twin_dependencies, twin_key


def test_each_soft_job_waits_for_the_job_of_its_twin_wherever_it_is_in_the_sweep():
    keys = [("soft0", "rigid0"), ("rigid0", None), ("rigid1", None), ("soft1", "rigid1")]
    assert twin_dependencies(keys) == {0: 1, 3: 2}


def test_soft_jobs_sharing_a_twin_outside_the_sweep_wait_for_the_first_of_them():
    keys = [("soft0", "rigid0"), ("soft_report0", "rigid0"), ("soft1", "rigid1")]
    assert twin_dependencies(keys) == {1: 0}


def test_rigid_only_sweep_has_no_dependencies():
    assert twin_dependencies([("rigid0", None), ("rigid1", None)]) == {}


def test_a_soft_config_names_the_hash_of_the_rigid_config_with_its_seed():
    rigid, none = twin_key(compose(["contact=rigid", "seed=3"]))
    soft, twin = twin_key(compose(["contact=soft", "seed=3"]))
    assert none is None and twin == rigid and soft != rigid
    assert twin_key(compose(["contact=soft_report", "seed=3"]))[1] == rigid
    assert twin_key(compose(["contact=soft", "seed=4"]))[1] != rigid


def test_soft_runs_that_differ_only_in_their_soil_phase_share_the_plain_rigid_twin():
    """The soil phase's length and curricula are read by the soft run alone: a later
    transfer (at a checkpoint the rigid run keeps anyway) or a restarted count must not
    retrain an identical rigid run."""
    rigid, _ = twin_key(compose(["contact=rigid", "scale=quick"]))
    for extra in (
        [],
        ["curriculum.soft_count=continue_twin", "scale.transfer_iteration=250"],
        ["scale.transfer_iteration=300"],
        ["curriculum.terrain_start_soft=900"],
        ["scale.soft_iterations=400"],
    ):
        soft, twin = twin_key(compose(["contact=soft", "scale=quick", *extra]))
        assert twin == rigid, extra
    # A soil phase shorter than a longer rigid run, transferred at that run's end.
    rigid, _ = twin_key(compose(["contact=rigid", "scale=quick", "scale.iterations=900"]))
    _, twin = twin_key(
        compose(
            [
                "contact=soft",
                "scale=quick",
                "scale.iterations=900",
                "scale.transfer_iteration=900",
                "scale.soft_iterations=600",
            ]
        )
    )
    assert twin == rigid
    # The same holds at a scale whose preset leaves the soil phase at the defaults.
    rigid, _ = twin_key(compose(["contact=rigid", "scale=smoke"]))
    _, twin = twin_key(compose(["contact=soft", "scale=smoke", "curriculum.soft_count=from_zero"]))
    assert twin == rigid


def test_a_speed_draw_kept_to_the_soil_leaves_the_twin_the_plain_rigid_run():
    rigid, _ = twin_key(compose(["contact=rigid", "scale=quick"]))
    speed = ["contact=soft", "scale=quick", "env.cmd_speed_max_m_s=0.4", "env.cmd_speed_share=0.3"]
    assert twin_key(compose([*speed, "env.cmd_speed_soil_only=true"]))[1] == rigid
    # Drawn in both phases, the speed is the twin's too.
    assert twin_key(compose([*speed, "env.cmd_speed_soil_only=false"]))[1] != rigid


def test_a_transfer_where_the_rigid_run_keeps_no_checkpoint_gets_its_own_twin():
    """quick keeps checkpoints every 50 iterations and at 600 (its end and its own transfer):
    a transfer at 310 needs a twin that saves there, so it is a different run."""
    rigid, _ = twin_key(compose(["contact=rigid", "scale=quick"]))
    _, twin = twin_key(compose(["contact=soft", "scale=quick", "scale.transfer_iteration=310"]))
    assert twin != rigid
