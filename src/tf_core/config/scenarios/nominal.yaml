# No dispersion: the reference must be tracked perfectly (Sec. IV: "the reference trajectory will be
# tracked perfectly if there are no trajectory dispersions and disturbances").
name: nominal
description: Nominal flight, no initial errors, nominal plant, calm air (Eq. 52 parameters)
initial_dispersion: {altitude_ft: 0.0, speed_fps: 0.0, gamma_deg: 0.0}
controller: {delta: 0.005, q_h: 30000.0, q_v: 1.0, q_gamma: 1.0, r_eta: 0.001, r_alpha: 0.2, tolerance: 1.0e-4, max_iterations: 50}
simulation: {step: 1.0e-4, rate_hz: 100.0, substeps: 10, ground_contact: continue}
paper:
  notes: The paper reports no numbers for the nominal flight; it states that tracking is perfect.
