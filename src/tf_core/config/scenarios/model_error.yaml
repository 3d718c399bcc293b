# Aerodynamic model error of Sec. IV (Eq. 55): the plant has 0.7 C_Lalpha and 2 C_D0; the controller
# keeps the nominal model. Q_gamma raised to 2.0; initial conditions of case 2 (Figs. 4-6).
name: model_error
description: Model error (Eq. 55), plant C_Lalpha x 0.7 and C_D0 x 2, Q_gamma = 2, case 2 start
initial_dispersion: {altitude_ft: 1400.0, speed_fps: 0.0, gamma_deg: 0.0}
plant: {cl_alpha_factor: 0.7, cd0_factor: 2.0}
controller: {delta: 0.005, q_h: 30000.0, q_v: 1.0, q_gamma: 2.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper: {notes: "No terminal numbers given; higher alpha and throttle than nominal; no significant overshoot in dy with Q_gamma = 2; pitch first dives then tracks."}
