# Vertical wind of Sec. IV (Eqs. 56-59), no initial error. The controller is told nothing of the wind.
name: wind0
description: Vertical wind w = 60 sin(2 pi x / 3500) ft/s (Eq. 59), dy(0) = 0, Q_h = 500000, Q_gamma = 2, delta = 0.0025
initial_dispersion: {altitude_ft: 0.0, speed_fps: 0.0, gamma_deg: 0.0}
wind: {kind: sinusoidal, amplitude_fps: 60.0, wavelength_ft: 3500.0}
controller: {delta: 0.0025, q_h: 500000.0, q_v: 1.0, q_gamma: 2.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper: {notes: "Reference tracked closely for the most part; wind shows most in the throttle."}
