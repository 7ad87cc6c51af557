# Granular regolith by 3D-RFT (Agarwal, Goldman & Kamrin 2023); everything but the per-face
# stress as `soft`. zeta carries the media scale xi_n (docs/rft3d.md, "The preset").
defaults:
  - soft
  - _self_
name: rft3d
kind: rft3d
zeta: 5.95e5
