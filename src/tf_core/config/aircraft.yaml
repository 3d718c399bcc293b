# Point-mass supersonic fighter of Lu & Pierson (1995), Sec. IV: Bryson-Desai-Hoffman (1969) "airplane 2".
# Units are in the key names. Values from the paper unless listed under `substitutes`: those are not in
# the paper and come from ../shared/paper/NOTES.md (best public data), which the reports say wherever used.
description: Lu & Pierson 1995 fighter; S and T_max are substitutes (NOTES.md)
substitutes: [reference_area_ft2, thrust]
weight_lbf: 34000.0              # W, constant (Sec. IV)
reference_area_ft2: 530.0        # S, SUBSTITUTE: Bryson-Desai-Hoffman 1969 aircraft; the paper gives none
atmosphere:
  sea_level_density_slug_ft3: 0.0023769   # standard sea level (NOTES.md)
  scale_height_ft: 23800.0                # Sec. III, below Eq. 23
aerodynamics:
  cl_alpha_per_rad_coeffs: [2.2371, 0.34008, -0.2615, 0.01085]                         # Eq. 41, M^0..M^3
  cd0_coeffs: [0.0065, -0.0022187, -0.01649, 0.043848, -0.028402, 0.005493]             # Eq. 42, M^0..M^5
  cl_alpha_factor: 1.0           # Eq. 55 model-error studies scale these in the *plant* only
  cd0_factor: 1.0
bounds:
  alpha_min_deg: -10.0           # Eq. 43
  alpha_max_deg: 20.0
  eta_min: 0.0                   # Eq. 44
  eta_max: 1.0
thrust:                          # T_max(M, y), SUBSTITUTE: Bryson-Desai-Hoffman 1969 table, bilinear interpolation
  mach: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8]
  altitude_ft: [0.0, 5000.0, 10000.0, 15000.0, 20000.0, 25000.0, 30000.0, 40000.0, 50000.0, 70000.0]
  max_thrust_klbf:               # rows: Mach; columns: altitude; thousands of lbf
    - [24.2, 24.0, 20.3, 17.3, 14.5, 12.2, 10.2,  5.7,  3.4, 0.1]
    - [28.0, 24.6, 21.1, 18.1, 15.2, 12.8, 10.7,  6.5,  3.9, 0.2]
    - [28.3, 25.2, 21.9, 18.7, 15.9, 13.4, 11.2,  7.3,  4.4, 0.4]
    - [30.8, 27.2, 23.8, 20.5, 17.3, 14.7, 12.3,  8.1,  4.9, 0.8]
    - [34.5, 30.3, 26.6, 23.2, 19.8, 16.8, 14.1,  9.4,  5.6, 1.1]
    - [37.9, 34.3, 30.4, 26.8, 23.3, 19.8, 16.8, 11.2,  6.8, 1.4]
    - [36.1, 38.0, 34.9, 31.3, 27.3, 23.6, 20.1, 13.4,  8.3, 1.7]
    - [34.3, 36.6, 38.5, 36.1, 31.6, 28.1, 24.2, 16.2, 10.0, 2.2]
    - [32.5, 35.2, 42.1, 38.7, 35.7, 32.0, 28.1, 19.3, 11.9, 2.9]
    - [30.7, 33.8, 45.7, 41.3, 39.8, 34.6, 31.1, 21.7, 13.3, 3.1]
