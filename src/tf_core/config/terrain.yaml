# Terrain profile F(x) = ground elevation + clearance (Lu & Pierson 1995, h* = F, Sec. III).
# *substitute*: the paper's own terrain (its Ref. 1) is not available; this is the analytic default of
# ../shared/paper/NOTES.md (beside the repository) ("Default terrain"). Loaded by tf_core.terrain.load_terrain.
kind: analytic            # analytic | sampled
x_final_ft: 65000.0       # end of the profile, ft, in (0, 1e7]; held constant beyond
clearance_ft: 200.0       # set clearance included in F, ft, in [0, 1e5]

analytic:
  rise_ft: 440.0          # smoothstep rise 10xi^3 - 15xi^4 + 6xi^5 over [0, x_final_ft], ft
  bumps:                  # height_ft * cos^4(pi (x - center_ft) / (2 half_width_ft)) on |x - c| < w
    - {center_ft: 14000.0, half_width_ft: 10000.0, height_ft: 300.0}
    - {center_ft: 33000.0, half_width_ft: 11000.0, height_ft: 400.0}
    - {center_ft: 51000.0, half_width_ft: 11000.0, height_ft: 200.0}

# Used when kind is sampled (validated either way). The CSV (downrange_ft,elevation_ft; '#' comments)
# is a synthetic ridge-and-valley profile, also a *substitute*; its header gives its formula and seed.
sampled:
  csv: terrain_profiles/ridges.csv   # relative to this file
  max_slope_deg: 8.0                 # |atan(dF/dx)| limit, deg, in (0, 45)
  max_curvature_per_ft: 3.0e-5       # |d2F/dx2| limit, 1/ft, in (0, 1e-2]; the analytic default peaks at 3.27e-5
  envelope_iterations: 10            # upper-envelope passes, [0, 100]

# kind: profile -- the lowest safe profile over a raw ground profile (tf_core.terrain.envelope), e.g. as
# written by `tf-terrain profile --out DIR` (DIR/terrain.yaml); clearance and contact are measured over
# the raw ground samples themselves. x_final_ft may be left out (the end of the samples).
#   profile:
#     csv: ground.csv                  # downrange_ft,elevation_ft or downrange_m,elevation_m
#     max_slope_deg: 8.0               # (0, 45)
#     knot_spacing_ft: 50.0            # B-spline knots, [1, 1000] ft
#     load_factors: {speed_fps: 1114.9, pull_up_g: 3.0, push_over_g: 0.0, rate_g_per_s: 2.0}
#     # or curvature: {pull_up_per_ft: 5.2e-5, push_over_per_ft: 2.6e-5, rate_per_ft2: 4.6e-8}
