# Tripping drill pipe out of an L-shaped well with cased and open hole: 9⅝"
# casing to the kickoff at 5,000 ft (μ 0.18), 8½" open hole through the build
# (to 90° at 6,900 ft, 4.7°/100 ft) and the 3,000 ft lateral (μ 0.32), 10 ppg
# mud.  9,200 ft of 5" drill pipe over 600 ft of 6½" collars, pulled at
# 60 ft/min from the steady state of that pull (initial: steady): the hook
# load holds at the steady trip-out value (athena steady gives the same).
# The static factor 1.2 × each interval's μ_d applies wherever a node sticks.
# One hole diameter serves both: 8.5 in, near the 8.681 in ID of 47 lb/ft casing.
name: Drill pipe out of cased and open hole
well:
  shape: l_shape
  depth: "9900 ft"
  kickoff: "5000 ft"
  build_end: "6900 ft"
  hole_diameter: "8.5 in"
  fluid_density: "10 ppg"
string:
  - pipe: {name: drill_pipe, length: "9200 ft", od: "5 in", id: "4.276 in", weight: "19.5 lb/ft"}
  - pipe: {name: collars, length: "600 ft", od: "6.5 in", id: "2.8125 in"}
surface:
  motion:
    velocity: [["0 s", "-60 ft/min"], ["2 s", "-60 ft/min"]]
friction:
  dynamic: 0.25             # where no interval applies (none here: the two cover the hole)
  static_factor: 1.2
  sticking_velocity: "0.01 ft/min"
  intervals:
    - {to: "5000 ft", dynamic: 0.18, name: casing}
    - {from: "5000 ft", dynamic: 0.32, name: open_hole}
damping: {stiffness_proportional: "50 ms"}
initial: steady
solver:
  element_length: "100 ft"
  dt: "5 ms"
  duration: "2 s"
  output_interval: "50 ms"
probes: [{name: casing_shoe, md: "5000 ft"}, {name: heel, md: "6900 ft"}]
