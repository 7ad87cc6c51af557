# As `soft`, with zeta as published: 2.15e7 N/m^3. The report multiplied by 1e8 instead of
# 1e6 when converting N/cm^3 x cm to SI (docs/conventions.md, "Zeta units"), so this medium is ~100x stiffer than
# its own derivation: a 3 cm foot carrying 5.47 N rests at ~1.7 mm. Kept to compare against
# the report's tables.
#
# soil_depth_m: the report's 0.05 m. In this medium (F(D) as derived in soft.yaml, 103 x
# larger) a foot carries 3 x its static load at 3.1 mm and reaches the 218.7 N force cap
# (40 x) at 11.9 mm, so only a load above the cap reaches the ground under 5 cm of soil;
# a deeper layer would change nothing below the cap.
defaults:
  - soft
  - _self_
name: soft_report
zeta: 2.15e7
soil_depth_m: 0.05
