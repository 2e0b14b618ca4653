# A short trip in an S-shaped well, for friction calibration (athena calibrate,
# README "Calibrating friction", test/test_calibrate.py, test/test_residuals.py):
# 8,000 ft of 5 in drill pipe and 500 ft of 6.5 in collars in a 9,000 ft S well
# (35° tangent from 3,000 to 5,000 ft, back to vertical at 7,000 ft), 10 ppg mud,
# μd 0.27, μs 0.32 (static_factor 32/27).  Pull out 12 s at 90 ft/min, stop,
# rotate 60 RPM for 10 s, stop, run in 12 s at 90 ft/min, rotate again.  Pulling
# and slacking off split the hook load by the axial drag; rotating frees the
# string axially and turns the drag into torque, so hook load and torque both
# carry μd.  A coarse mesh (500 ft elements, 5 ms steps): each replay of the 60 s
# bag takes well under a second.  athena_ros.synthetic makes its bags
# (scripts/make_calibration_bag.py the bundled one, config/bags/calibration_trip/).
name: Trip in an S-shaped well
well:
  shape: s_shape
  depth: "9000 ft"
  kickoff: "1500 ft"
  build_end: "3000 ft"
  inclination: 35
  drop_start: "5000 ft"
  drop_end: "7000 ft"
  hole_diameter: "8.5 in"
  fluid_density: "10 ppg"
string:
  - pipe: {name: drill_pipe, length: "8000 ft", od: "5 in", id: "4.276 in"}
  - pipe: {name: collars, length: "500 ft", od: "6.5 in", id: "2.8125 in"}
bottom:
  condition: free
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["2 s", "0 ft/min"], ["3 s", "-90 ft/min"], ["15 s", "-90 ft/min"],
               ["16 s", "0 ft/min"], ["30 s", "0 ft/min"], ["31 s", "90 ft/min"], ["43 s", "90 ft/min"],
               ["44 s", "0 ft/min"], ["60 s", "0 ft/min"]]
  rotation:
    rpm: [["0 s", 0], ["18 s", 0], ["19 s", 60], ["28 s", 60], ["29 s", 0], ["46 s", 0], ["47 s", 60], ["60 s", 60]]
damping:
  viscous: "20 N*s/m^2"   # the mud's drag: the string's axial modes (period ~3 s) ring down in a few seconds
friction:
  dynamic: 0.27
  static_factor: 1.1851851851851851
  sticking_velocity: "0.01 ft/min"
initial: rest
solver:
  element_length: "500 ft"
  dt: "5 ms"
  scheme: simple
  duration: "60 s"
  output_interval: "50 ms"
