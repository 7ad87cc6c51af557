"""lunarexp: locomotion experiments with a lunar quadruped on rigid ground and granular regolith."""

__version__ = "0.1.0"
