# As `soft` (Li's RFT), with zeta from 3D-RFT's media scale for a lunar simulant:
# zeta = 0.87574 xi_n = 5.21e5 N/m^3 (docs/rft.md, "Zeta from the 3D-RFT media scale").
defaults:
  - soft
  - _self_
name: soft_agarwal
zeta: 5.21e5
