# Granular regolith by Li's RFT on the 688-face hemisphere, 800 Hz; zeta and the
# layer depth derived in docs/rft.md, "The soil presets' values".
name: soft
kind: rft
physics_hz: 800
zeta: 2.08e5
soil_depth_m: 0.12
