# As `soft` at the report's published zeta, 2.15e7 N/m^3 (its 1e8 unit slip) and its
# 0.05 m layer: docs/rft.md, "The soil presets' values".
defaults:
  - soft
  - _self_
name: soft_report
zeta: 2.15e7
soil_depth_m: 0.05
