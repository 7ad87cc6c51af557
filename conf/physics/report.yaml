# MuJoCo's defaults, as the report ran them: Newton solver (at most 100 iterations, 50
# line-search iterations, tolerance 1e-8), pyramidal friction cone, and every robot
# collision geom (base box, thigh and shank capsules, feet) against the ground.
name: report
solver: newton
iterations: 100
ls_iterations: 50
cone: pyramidal
collide: all
