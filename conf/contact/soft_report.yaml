# As `soft`, with zeta as published: 2.15e7 N/m^3. The report multiplied by 1e8 instead of
# 1e6 when converting N/cm^3 x cm to SI (docs/conventions.md, "Zeta units"), so this medium is ~100x stiffer than
# its own derivation: a 3 cm foot carrying 5.47 N rests at ~1.7 mm. Kept to compare against
# the report's tables.
defaults:
  - soft
  - _self_
name: soft_report
zeta: 2.15e7
