# Vertical wind of Sec. IV (Eqs. 56-59) with a 600 ft initial altitude error (Fig. 7, second history).
name: wind600
description: Vertical wind (Eq. 59) with dy(0) = 600 ft, Q_h = 500000, Q_gamma = 2, delta = 0.0025
initial_dispersion: {altitude_ft: 600.0, speed_fps: 0.0, gamma_deg: 0.0}
wind: {kind: sinusoidal, amplitude_fps: 60.0, wavelength_ft: 3500.0}
controller: {delta: 0.0025, q_h: 500000.0, q_v: 1.0, q_gamma: 2.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper: {notes: "Overshoot/undershoot in the initial portion (Fig. 7); the paper says wind knowledge would reduce it."}
