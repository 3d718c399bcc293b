# Case 2 of Sec. IV (Eq. 54): start 1400 ft high, no speed or flight-path error.
name: case2
description: Case 2 (Eq. 54), dy(0) = 1400 ft, dv(0) = 0, dgamma(0) = 0
initial_dispersion: {altitude_ft: 1400.0, speed_fps: 0.0, gamma_deg: 0.0}
controller: {delta: 0.005, q_h: 30000.0, q_v: 1.0, q_gamma: 1.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper: {dy_f_ft: 0.03, dv_f_fps: 4.2, dgamma_f_deg: -0.0002,
        notes: "Both controls saturate at first; the paper shows a graceful convergence onto the reference."}
