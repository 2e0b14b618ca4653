# Parameters of the athena_twin node (ros.md "Parameters"); SI units.
#   athena_twin --ros-args --params-file config/twin.yaml -p scenario:=my_well.yaml
# Ranges are enforced by the node's parameter descriptors; a value out of range
# stops the node at start with exit status 2.  A whole number is fine for a double
# (publish_rate: 50 is 50.0).
athena_twin:
  ros__parameters:
    scenario: config/scenarios/cable_pickup_stuck_tool.yaml   # well, string, friction, solver (motion ignored)
    dt: 0.001                # model step, s (read-only; 0 = the scenario's solver.dt), [0, 0.05]
    publish_rate: 50.0       # output samples per second of model time, Hz, [0.1, 1000]
    tick_rate: 100.0         # how often the model is advanced to the clock, Hz, [1, 2000]
    downhole_probe: ""       # probe for downhole/tension; "" = top of the first tool/jar/fish section
    input_timeout: 1.0       # s: older input is stale (WARN; ERROR at 5x), [0.01, 3600]
    max_lag: 0.5             # s: lag beyond which the model skips ahead (overrun), [0.01, 60], >= 5/tick_rate + 2 dt
    safe_working_load: 0.0   # N: tension alarm threshold; 0 = off, [0, 1e8]
    td_alarm_distance: 30.0  # m: APPROACHING TD alarm while the tool is this close to TD (well depth); 0 = off
    surface_alarm_distance: 60.0  # m: TOOL NEAR SURFACE alarm while the tool's MD is below this; 0 = off
    input_delay: 0.05        # s: the model runs this far behind the clock, so a stamped input (surface/joint_states)
                             #    arriving up to this late takes effect at its header stamp, [0, 1]
    foxglove_port: 0         # Foxglove WebSocket server (live view, layout config/foxglove/athena.json); 0 = off
    foxglove_host: 127.0.0.1 # its address; 0.0.0.0 to let Foxglove on another machine connect
    record: true             # record every input and output to a rosbag2 MCAP bag
    record_dir: runs         # each run's bag goes to record_dir/<scenario>_<date>_<time>
    use_sim_time: false      # true: follow /clock (e.g. athena play --clock)
