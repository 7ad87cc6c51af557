"""lunarexp: locomotion experiments with a lunar quadruped on rigid ground and granular regolith."""

import os

# How long libgomp's idle threads spin before they sleep, in spins (GOMP_SPINCOUNT; libgomp
# estimates about 100 per microsecond, so 10000 is ~0.1 ms). Every physics substep
# alternates MuJoCo's batch threads with OpenMP regions (numba's RFT kernel, torch's policy
# inference), and libgomp's default (~3 ms of spinning) takes the cores MuJoCo needs next:
# a soft substep cost 1.97x a rigid one with it, against ~1.5x without. Not spinning at all
# (OMP_WAIT_POLICY=PASSIVE, this package's earlier setting) puts torch's second thread to
# sleep between the PPO update's hundreds of small operators, so a 2-thread update ran no
# faster than a 1-thread one (0.39 s, 30 % of a rigid quick iteration). 0.1 ms covers the
# gaps inside the update and not the milliseconds MuJoCo steps: measured on 2 cores, the
# update's share of a rigid quick iteration fell from 30 % to 25 % (medians of nine
# passes) with collection and soft substeps as fast as passive (docs/ablations.md). It
# schedules threads only: trained weights are the same bit for bit. libgomp reads this
# once when it loads (with torch), so it only takes effect if lunarexp is imported first;
# a user's OMP_WAIT_POLICY or GOMP_SPINCOUNT wins.
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = "10000"

__version__ = "0.1.0"
