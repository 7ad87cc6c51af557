"""Report tables from the query results of :mod:`lunarexp.report.queries` (pure pandas).

Every table is a :class:`ReportTable`: ``data`` holds the numbers (long format, what CSV
gets), ``display`` the formatted table (what markdown and LaTeX get). One module per job:

- :mod:`.common`: the table record, contact and scenario order, the number format;
- :mod:`.stats`: mean, sd (n - 1 denominator) and max from partial sums, Welch and
  paired t intervals (``scipy.stats``);
- :mod:`.traversal`: the per-scenario traversal tables, with rows "without P_elec" (the
  drives' constant electronics draw taken out of the loss, total power and total energy);
- :mod:`.seeds`: the across-seeds table (Welch interval over per-run means);
- :mod:`.gait`: the gait table, stance by the evaluation's stance rule;
- :mod:`.outliers`: traversals above median + 3 MAD (scaled to sd) of their group
  and 5 % above its median;
- :mod:`.formats`: rendering to markdown, LaTeX or CSV.

Every name is importable from here.
"""

from lunarexp.report.tables.common import (
    REFERENCE_CONTACT,
    ReportTable,
    contact_order,
    fmt,
    scenario_order,
)
from lunarexp.report.tables.formats import FILE_SUFFIXES, render
from lunarexp.report.tables.gait import (
    FOOT_NAMES,
    GAIT_COLUMNS,
    gait_table,
    rollout_gait,
    rollout_stance,
)
from lunarexp.report.tables.outliers import (
    MAD_TO_SD,
    OUTLIER_MADS,
    OUTLIER_METRICS,
    OUTLIER_MIN_EXCESS,
    outliers_table,
)
from lunarexp.report.tables.seeds import SEED_METRICS, per_run_means, seeds_table
from lunarexp.report.tables.stats import (
    WelchInterval,
    paired_interval,
    stats_from_sums,
    student_t_quantile,
    welch_interval,
)
from lunarexp.report.tables.traversal import (
    METRIC_LABELS,
    traversal_stats,
    traversal_table,
    without_electronics,
)

__all__ = [
    "FILE_SUFFIXES",
    "FOOT_NAMES",
    "GAIT_COLUMNS",
    "MAD_TO_SD",
    "METRIC_LABELS",
    "OUTLIER_MADS",
    "OUTLIER_MIN_EXCESS",
    "OUTLIER_METRICS",
    "REFERENCE_CONTACT",
    "SEED_METRICS",
    "ReportTable",
    "WelchInterval",
    "contact_order",
    "fmt",
    "gait_table",
    "outliers_table",
    "paired_interval",
    "per_run_means",
    "render",
    "rollout_gait",
    "rollout_stance",
    "scenario_order",
    "seeds_table",
    "stats_from_sums",
    "student_t_quantile",
    "traversal_stats",
    "traversal_table",
    "welch_interval",
    "without_electronics",
]
