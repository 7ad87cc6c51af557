# Granular regolith by RFT (Li, Zhang & Goldman 2013) on the 688-face hemisphere, 800 Hz.
#
# zeta, unit-consistent derivation (docs/conventions.md, "Zeta units"):
#   Li's supplementary scaling for closely packed poppy seeds: 0.488 (N/cm^3 per unit of
#   the generic fit, whose vertical-intrusion value alpha_z(0, pi/2) = 1).
#   N/cm^3 -> N/m^3: x 1e6 (stress [Pa] = alpha [N/cm^3] x 1e6 x depth [m]).
#   Earth -> Moon gravity: x 1.62 / 9.81 = 0.165 (frictional media scale with rho g).
#   Poppy seeds (580 kg/m^3) -> JSC-1A lunar simulant (1500 kg/m^3): x 1500 / 580.
#   zeta = 0.488 x 1e6 x 0.165 x 1500 / 580 = 2.08e5 N/m^3.
# For a 3 cm hemisphere carrying a quarter of the lunar weight (5.47 N) the intrusion force
# equals the load at about 20 mm depth (a landing foot stays deeper, where the soil stopped
# it: docs/rft.md, "Soil at rest").
#
# soil_depth_m: 0.12 m, so that dynamic loads stand on the soil, not on the ground under it.
#   Vertical RFT force on the R = 3 cm hemisphere with its lowest point D deep (Li's
#   straight-down intrusion, alpha_z = 0.564 + 0.436 cos 2 beta on the face at polar angle
#   beta; the same at rest): F(D) = zeta 2 pi R^2 int (D - R (1 - cos b)) alpha_z(b) sin b db,
#   which for D >= R is zeta 2 pi R^2 (0.4187 D - 0.1367 R) = 492 N/m x D - 4.8 N.
#   Per-foot static load 13.5 x 1.62 / 4 = 5.47 N. The RFT kernel (688 faces) gives, depth for:
#     1 x static 20.6 mm | 3 x 43.4 mm | 4 x (whole robot on one foot) 54.6 mm
#     8 x 99.3 mm | the 218.7 N force cap (40 x) 457 mm.
#   The report's 5 cm layer carries at most F(0.05) = 19.6 N = 3.6 x static: a scripted trot
#   (+-0.3 rad hip pitch and knee at 1.5 Hz) pushes feet 82 mm deep, and 14 % of its foot
#   samples touch the ground under a 5 cm layer. A 0.12 m layer carries 53.9 N = 9.9 x static
#   (2.5 x the robot's weight on one foot; none of that trot's samples bottom out), and it
#   is as deep as it is worth: with the legs in the default pose the base underside is 0.13 m
#   above the feet, so a foot much deeper puts the base on the soil first.
name: soft
kind: rft
physics_hz: 800
zeta: 2.08e5
soil_depth_m: 0.12
