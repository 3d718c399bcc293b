# Terrain: the lowest safe profile over the synthetic ridge-and-valley ground of ridges.csv (a
# *substitute*, see its header), as `tf-terrain profile --csv ridges.csv` builds it: clearance over the
# raw ground samples, slope, curvature and load-factor-rate limits (tf_core.terrain.envelope). Flown by
# `tf-campaign run --terrain` and `tf-fly --terrain` to measure the law and the fly-up over sampled
# ground (README, fly-up protection). Loaded by tf_core.terrain.load_terrain.
kind: profile
clearance_ft: 200.0       # set clearance included in F, ft, in [0, 1e5]
profile:
  csv: ridges.csv         # relative to this file: downrange_ft,elevation_ft
  max_slope_deg: 8.0
  knot_spacing_ft: 50.0
  load_factors: {speed_fps: 1114.9, pull_up_g: 3.0, push_over_g: 0.0, rate_g_per_s: 2.0}
