"""The lunarexp record: a SQL database (SQLite file by default, PostgreSQL by URL).

``open_db(url)`` gives an engine on a current schema; ``RunRegistry`` claims and tracks
runs; ``write_iteration`` / ``store_rollout(s)`` record training and evaluation results.
"""

from lunarexp.db.claims import Heartbeat, LostClaimError, Resolution
from lunarexp.db.engine import begin_write, make_engine, retrying, with_retry
from lunarexp.db.migrations import (
    MIGRATIONS,
    SCHEMA_VERSION,
    CorruptDatabaseError,
    SchemaError,
    init_db,
    open_db,
)
from lunarexp.db.models import (
    Base,
    Evaluation,
    FootSample,
    JointSample,
    Rollout,
    RolloutMoments,
    Run,
    SchemaInfo,
    TrainIteration,
    TrainRewardTerm,
)
from lunarexp.db.registry import RunRecord, RunRegistry
from lunarexp.db.train_sink import DatabaseSink
from lunarexp.db.writes import (
    delete_iterations_after,
    delete_run_results,
    store_rollout,
    store_rollouts,
    write_iteration,
)

__all__ = [
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "Base",
    "CorruptDatabaseError",
    "DatabaseSink",
    "Evaluation",
    "FootSample",
    "Heartbeat",
    "JointSample",
    "LostClaimError",
    "Resolution",
    "Rollout",
    "RolloutMoments",
    "Run",
    "RunRecord",
    "RunRegistry",
    "SchemaError",
    "SchemaInfo",
    "TrainIteration",
    "TrainRewardTerm",
    "begin_write",
    "delete_iterations_after",
    "delete_run_results",
    "init_db",
    "make_engine",
    "open_db",
    "retrying",
    "store_rollout",
    "store_rollouts",
    "with_retry",
    "write_iteration",
]
