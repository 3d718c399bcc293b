# The dispersed flights of the NMPC comparison (benchmarks/compare_nmpc.py, issue 15): the nominal
# scenario's reference and gains, started off it by up to 1,500 ft high, +-60 ft/s (1 sd) and -5..10
# deg in flight path, with a plant whose lift slope and zero-lift drag differ from the controllers'
# model (Eq. 55). The benchmark flies these flights with the paper's law (paper and tuned gains,
# batched) and with the NMPC (flight by flight), each for the first max_flight_time_s seconds: the
# dispersion's transient. Flown to the end with the law (batched, 2026-12-17), every contact of these
# 200 flights came before 12.4 s (paper gains: 60 contacts at 5.1-7.1 s; tuned gains: 33 at 6.3-12.4 s),
# so 15 s holds them all. Any flight of it can be replayed alone: tf-campaign replay DIR --flight K.
name: nmpc_comparison
description: Initial errors up to 1,500 ft high and a weaker, draggier plant, the first 15 s
scenario: nominal
flights: 200
seed: 15
batch_size: 100
max_flight_time_s: 15
ground_contact: stop
initial:
  altitude_ft: {dist: uniform, low: -100.0, high: 1500.0}
  speed_fps: {dist: normal, mean: 0.0, std: 60.0}
  gamma_deg: {dist: uniform, low: -5.0, high: 10.0}
plant:
  cl_alpha_factor: {dist: uniform, low: 0.85, high: 1.0}
  cd0_factor: {dist: uniform, low: 1.0, high: 1.6}
