# "Gently sloped" Perlin heightfield (report): 3 m features, 0.3 m peak-to-peak at
# difficulty 1 (slopes up to ~20 degrees). The terrain curriculum raises the difficulty
# from 0 at its start iteration by 0.75e-3 per (report-scale) iteration.
name: perlin_gentle
kind: perlin
size_m: 24.0
resolution_m: 0.1
max_height_m: 0.3
wavelength_m: 3.0
octaves: 2
