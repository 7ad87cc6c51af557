# MuJoCo rigid Coulomb contact on sphere feet, 400 Hz (report).
# Friction per environment: static U[0.3, 1.0], dynamic = static x U[0.3, 1.1] (>= 0.1).
# MuJoCo has one sliding coefficient (docs/conventions.md, "Friction mapping"): we use the dynamic one, since it is
# the coefficient of a sliding foot; `contact.friction.mapping` selects static or mean.
name: rigid
kind: rigid
physics_hz: 400
