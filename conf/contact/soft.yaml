# Granular regolith by RFT (Li, Zhang & Goldman 2013) on the 688-face hemisphere, 800 Hz.
#
# zeta, unit-consistent derivation (docs/conventions.md, "Zeta units"):
#   Li's supplementary scaling for closely packed poppy seeds: 0.488 (N/cm^3 per unit of
#   the generic fit, whose vertical-intrusion value alpha_z(0, pi/2) = 1).
#   N/cm^3 -> N/m^3: x 1e6 (stress [Pa] = alpha [N/cm^3] x 1e6 x depth [m]).
#   Earth -> Moon gravity: x 1.62 / 9.81 = 0.165 (frictional media scale with rho g).
#   Poppy seeds (580 kg/m^3) -> JSC-1A lunar simulant (1500 kg/m^3): x 1500 / 580.
#   zeta = 0.488 x 1e6 x 0.165 x 1500 / 580 = 2.08e5 N/m^3.
# For a 3 cm hemisphere carrying a quarter of the lunar weight (5.47 N) this rests at about
# 20 mm depth, inside the 50 mm soil layer.
name: soft
kind: rft
physics_hz: 800
zeta: 2.08e5
soil_depth_m: 0.05
