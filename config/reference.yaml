# Terrain-following reference problem (Lu & Pierson 1995, Eqs. 24-27, 45-46).
description: boundary conditions of Eqs. 45-46, throttle band 0.3-0.7, phi = 0.5 (Sec. IV)
initial:                 # Eq. 45
  altitude_ft: 200.0
  gamma_deg: 0.0
  speed_fps: 557.5       # M 0.5
final:                   # Eq. 46, at x_f = terrain.x_final_ft
  altitude_ft: 640.0
  gamma_deg: 0.0
  speed_fps: 1114.9      # M 1.0
throttle_band:           # Sec. IV: the reference is limited to 0.3 <= eta <= 0.7
  eta_low: 0.3
  eta_high: 0.7
phi: 0.5                 # weight of flight time in Eq. 27
step: 1.0e-4             # RK4 step in dimensionless X (about 3.9 ft), the paper's integration step
