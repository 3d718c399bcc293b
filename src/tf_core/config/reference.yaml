# Terrain-following reference problem (Lu & Pierson 1995, Eqs. 24-27, 45-46).
# The reference flies h* = F exactly, so the boundary altitudes and flight-path angles are those of the
# terrain at its ends: left out (or `terrain`), they are taken from it (for the default terrain
# 200 ft, 0 deg and 640 ft, 0 deg, the paper's Eqs. 45-46). Given explicitly they must match F to
# 1e-6 ft and atan F' to 1e-9 rad.
description: boundary conditions of Eqs. 45-46, throttle band 0.3-0.7, phi = 0.5 (Sec. IV)
initial:                 # Eq. 45, at x = 0
  speed_fps: 557.5       # M 0.5
final:                   # Eq. 46, at x_f = terrain.x_final_ft
  speed_fps: 1114.9      # M 1.0
throttle_band:           # Sec. IV: the reference is limited to 0.3 <= eta <= 0.7
  eta_low: 0.3
  eta_high: 0.7
phi: 0.5                 # weight of flight time in Eq. 27
step: 1.0e-4             # RK4 step in dimensionless X (about 3.9 ft), the paper's integration step
