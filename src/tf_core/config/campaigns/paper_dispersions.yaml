# Dispersions around the paper's case 1 (Eq. 53: 600 ft high, 557.5 ft/s fast, 10 deg climbing) and
# its model-error and wind studies (Eqs. 55, 59), flown with the paper's gains (Eq. 52), plus the
# dynamics the point-mass model leaves out (an alpha inner loop and engine lag) and sensor errors.
# (Turbulence is left out here to keep the 1,000 flights within minutes on a 2-core host.)
name: paper_dispersions
description: Case 1 initial errors dispersed, model error, Eq. 59 wind, sensors, actuators
scenario: case1
flights: 1000
seed: 19950101
batch_size: 250
max_flight_time_s: 600
ground_contact: stop
initial:
  altitude_ft: {dist: truncated_normal, mean: 600.0, std: 300.0, low: 0.0, high: 1400.0}
  speed_fps: {dist: uniform, low: 0.0, high: 557.5}
  gamma_deg: {dist: normal, mean: 0.0, std: 4.0}
plant:
  cl_alpha_factor: {dist: uniform, low: 0.7, high: 1.1}
  cd0_factor: {dist: uniform, low: 1.0, high: 2.0}
  thrust_factor: {dist: normal, mean: 1.0, std: 0.03}
  weight_factor: {dist: uniform, low: 0.95, high: 1.05}
wind:
  amplitude_fps: {dist: uniform, low: 0.0, high: 60.0}
  wavelength_ft: {dist: uniform, low: 2500.0, high: 5000.0}
  phase_deg: {dist: uniform, low: 0.0, high: 360.0}
sensors:
  altitude_bias_ft: {dist: normal, mean: 0.0, std: 5.0}
  altitude_noise_ft: 2.0
  gamma_noise_deg: 0.05
actuators:
  alpha_frequency_rad_s: {dist: uniform, low: 6.0, high: 12.0}
  alpha_damping: 0.7
  engine_lag_s: {dist: uniform, low: 0.3, high: 1.0}
