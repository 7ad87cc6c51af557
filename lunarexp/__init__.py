"""lunarexp: locomotion experiments with a lunar quadruped on rigid ground and granular regolith."""

import os

# Every physics substep alternates MuJoCo's batch threads and an OpenMP parallel region
# (numba's RFT kernel; torch's policy inference each control step). libgomp's default
# spins its idle threads after each region, taking the cores MuJoCo needs next: measured
# here (2 cores), passive waiting makes a soft substep 25 % cheaper and rigid collection
# 8 % faster, and costs PPO updates 6 %. libgomp reads this once when it loads (with
# torch), so it only takes effect if lunarexp is imported first; a user's value wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
