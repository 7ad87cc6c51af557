# The report's solver settings with collisions of the feet only: the same simulation
# while an episode runs; measured: docs/quick-preset.md, "Feet-only collisions".
name: fast
solver: newton
iterations: 100
ls_iterations: 50
cone: pyramidal
collide: feet
