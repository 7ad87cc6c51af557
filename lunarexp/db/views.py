"""SQL views for the common joins, so that one's own SQL needs no knowledge of the claim
tables (``runs.status``, ``evaluations``): ``pd.read_sql("SELECT * FROM home_rollouts", url)``.

- ``home_rollouts``: one row per traversal of a completed run's home evaluation (the
  contact it was trained on; a rollout written before evaluations had their own table
  counts as home), with the run's ``config_hash``, ``contact``, ``seed``,
  ``train_physics_hz`` and ``study_name``;
- ``evaluation_rollouts``: one row per traversal of every completed evaluation of a
  completed run, home or not, with the policy's run columns as above and the evaluation's
  ``ground_contact``, ``home`` and ``eval_config_hash``.

A run or evaluation still being written, failed or interrupted has no rows in either, so
nothing half-written reads as a result. Columns: docs/usage.md, "Your own SQL". The views
name their columns, so a later migration that changes one drops and recreates them.
"""

from __future__ import annotations

from sqlalchemy import Connection, text

_RUN_COLUMNS = "r.config_hash, r.contact, r.seed, r.train_physics_hz, r.study_name"
_ROLLOUT_COLUMNS = (
    'ro.id AS rollout_id, ro.run_id, ro.evaluation_id, ro.scenario, ro."index" AS '
    "traversal_index, ro.eval_seed, ro.cmd_vx_m_s, ro.cmd_vy_m_s, ro.cmd_yaw_rate_rad_s, "
    "ro.duration_s, ro.distance_m, ro.path_length_m, ro.mech_energy_j, ro.total_energy_j, "
    "ro.mcot, ro.tracking_error, ro.net_tracking_error, ro.fell, ro.diverged, "
    "ro.bottomed_fraction, ro.friction, ro.start_x_m, ro.start_y_m, ro.start_yaw_rad"
)

VIEWS: dict[str, str] = {
    "home_rollouts": f"""
        SELECT {_RUN_COLUMNS}, {_ROLLOUT_COLUMNS}
        FROM rollouts ro JOIN runs r ON r.id = ro.run_id
        WHERE r.status = 'completed' AND (ro.evaluation_id IS NULL OR ro.evaluation_id IN
            (SELECT e.id FROM evaluations e WHERE e.home AND e.status = 'completed'))
    """,
    "evaluation_rollouts": f"""
        SELECT {_RUN_COLUMNS}, e.contact AS ground_contact, e.home, e.eval_config_hash,
               {_ROLLOUT_COLUMNS}
        FROM rollouts ro JOIN evaluations e ON e.id = ro.evaluation_id
        JOIN runs r ON r.id = e.policy_run_id
        WHERE r.status = 'completed' AND e.status = 'completed'
    """,
}
"""View name -> its SELECT."""


def create_views(conn: Connection) -> None:
    """(Re)create every view of :data:`VIEWS` in ``conn``'s transaction."""
    for name, select in VIEWS.items():
        conn.execute(text(f"DROP VIEW IF EXISTS {name}"))
        conn.execute(text(f"CREATE VIEW {name} AS {select}"))
