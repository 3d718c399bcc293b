# Parameters of the node suite (ros__parameters form):
#   tf_sim_node --ros-args --params-file config/nodes.yaml
# Values not set here come from the scenario named by `scenario` (config/scenarios/<name>.yaml):
# rate_hz, substeps, dispersion_*, cl_alpha_factor, cd0_factor, wind_*, ground_contact on the sim,
# and the controller weights. Setting one of them here overrides the scenario's value. Units are SI.
tf_reference_node:
  ros__parameters:
    reference_file: ""          # empty: generate from config/aircraft.yaml, terrain.yaml, reference.yaml
    path_poses: 500             # poses in /tf/reference_path and /tf/terrain_path

tf_sim_node:
  ros__parameters:
    scenario: case1
    mode: lockstep              # lockstep | realtime
    max_flight_time_s: 600.0    # s of simulated time, then the flight ends with time_limit
    clock_period_s: 0.1         # s of simulated time between /clock messages (lock-step; 0: every step)
    controller_timeout_s: 10.0  # s without the awaited command before the flight ends
    stale_command_timeout_s: 0.1  # s (real time): an older command is reported stale
    reference_timeout_s: 30.0   # s to wait for /tf/reference at start
    wait_for_subscribers: 1     # subscriptions on /tf/state before the flight starts
    exit_on_end: false

tf_controller_node:
  ros__parameters:
    scenario: case1
    mode: lockstep              # lockstep | realtime (set use_sim_time: true for lockstep)
    use_sim_time: true
    reference_timeout_s: 30.0   # s to wait for /tf/reference before exiting with status 1
