"""Report figures: joint torques, power, footfall diagram, metric distributions, training.

One module per figure family: :mod:`.traces` (joint torque and power against time, per
leg), :mod:`.footfall` (stance bars per foot), :mod:`.distributions` (per-traversal
metrics by group), :mod:`.training` (curves against the PPO iteration), with the colours
and the Agg canvas they share in :mod:`.style`. Every name is importable from here.

Conventions: every function builds a :class:`matplotlib.figure.Figure` on the Agg canvas
directly (no pyplot) and returns it, writing a PNG too given ``png_path``. Time in s on
the x axis; torque in N m; power in W. Colours follow the report: joints yaw red, pitch
blue, knee green; mechanical power blue, total red. Contact models have their own colours
(:data:`CONTACT_COLORS`), used where they share axes. The ``*_by_leg``, ``*_stack``,
``*_overlay`` and training functions put contact models next to each other, which is the
comparison the report is about.
"""

from lunarexp.analysis.plots.distributions import plot_distributions, plot_metric_overlay
from lunarexp.analysis.plots.footfall import plot_footfall, plot_footfall_stack
from lunarexp.analysis.plots.style import (
    CONTACT_COLORS,
    JOINT_KIND_COLORS,
    MECH_COLOR,
    PNG_DPI,
    TOTAL_COLOR,
    contact_colors,
)
from lunarexp.analysis.plots.traces import plot_joint_torques, plot_joints_by_leg, plot_power
from lunarexp.analysis.plots.training import plot_reward_terms, plot_training_curves

__all__ = [
    "CONTACT_COLORS",
    "JOINT_KIND_COLORS",
    "MECH_COLOR",
    "PNG_DPI",
    "TOTAL_COLOR",
    "contact_colors",
    "plot_distributions",
    "plot_footfall",
    "plot_footfall_stack",
    "plot_joint_torques",
    "plot_joints_by_leg",
    "plot_metric_overlay",
    "plot_power",
    "plot_reward_terms",
    "plot_training_curves",
]
