# Parameters of the node suite (ros__parameters form):
#   tf_sim_node --ros-args --params-file config/nodes.yaml
# Only what differs from the nodes' own defaults is set here. A parameter not set takes its default from
# the scenario named by `scenario` (config/scenarios/<name>.yaml: rate_hz, substeps, dispersion_*,
# cl_alpha_factor, cd0_factor, wind_*, ground_contact on the sim, and the controller weights), else from
# its declaration (tf_core.parameters, and each node's <package>/parameters.py), which also gives its
# range and unit (SI); every node lists them with `--ros-args` and `describe_parameters`, and the README
# tables them. Setting one here, e.g. `max_flight_time_s: 120.0` under tf_sim_node, overrides it.
tf_sim_node:
  ros__parameters:
    scenario: case1
    mode: lockstep              # lockstep | realtime

tf_controller_node:
  ros__parameters:
    scenario: case1
    mode: lockstep              # lockstep | realtime (set use_sim_time: true for lockstep)
    use_sim_time: true
