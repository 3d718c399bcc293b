# Case 1 of Sec. IV (Eq. 53): start 600 ft high, 557.5 ft/s fast (M 1.0 instead of 0.5), 10 deg climbing.
name: case1
description: Case 1 (Eq. 53), dy(0) = 600 ft, dv(0) = 557.5 ft/s, dgamma(0) = 10 deg
initial_dispersion: {altitude_ft: 600.0, speed_fps: 557.5, gamma_deg: 10.0}
controller: {delta: 0.005, q_h: 30000.0, q_v: 1.0, q_gamma: 1.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
# The paper flew on to x_f whatever happened; keep that so terminal errors compare with its numbers.
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper: {dy_f_ft: 0.07, dv_f_fps: 4.8, dgamma_f_deg: 0.0003,
        notes: "Both controls saturate at first; mostly one fixed-point iteration, 3-4 at a few initial points."}
