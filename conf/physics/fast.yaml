# The report's solver settings with collisions of the feet only (the base box and the thigh
# and shank capsules no longer collide with the ground). The episode ends as soon as one of
# those geoms is at or below the surface (a geometric rule, not MuJoCo's contacts), so while
# an episode runs they have no contacts to resolve: the scripted 1.5 Hz trot of
# tests/envs/test_physics_equivalence.py gives the same joint states, step for step, on flat
# and Perlin terrain under rigid contact and on soil; a dropped base still ends its episode
# at the derived step. Measured on 2 shared cores (256 envs, untrained quick actor, Perlin
# heightfield at difficulty 0 and 0.3; benchmarks/collection.py, medians of within-round
# ratios): 4-14 % less CPU per control step, from the collision pass alone (Newton
# converges in about one iteration here, so its iteration limits cost nothing).
#
# Measured and not used (the same trot at friction 0.8 / 1.0, 5 s, about 1 m walked; the
# check: base path within 1 cm, mean |torque| within 2 %, mechanical power within 3 %):
#  - PGS, 10 or 20 iterations: path off by 34-79 mm (torque, power within 1 %); PGS 10
#    with feet-only collisions 24-26 % less CPU than the report settings, 10-13 % less
#    than feet-only alone;
#  - CG, 10 iterations: path off by 25-50 mm, and slower than Newton;
#  - elliptic cone: path off by 6-17 cm, torque +8-9 %, power +5-8 %; slower;
#  - Newton at 5 iterations: identical here, and no cheaper (kept at MuJoCo's limits);
#  - 200 Hz physics instead of 400 Hz (contact.physics_hz): 1.7x less CPU, but torque
#    +1.8-2.6 %, power +4.7-5.4 %, path off by 4-11 cm (800 Hz differs from 400 Hz by
#    1-2.9 % in torque and power: the report's rate is not converged either).
name: fast
solver: newton
iterations: 100
ls_iterations: 50
cone: pyramidal
collide: feet
