# Drill pipe tripped into an L-shaped well and tagging bottom: 5" drill pipe
# over 300 ft of 6½" collars, vertical to the kickoff at 4,000 ft, a 4.5°/100 ft
# build to 90° at 6,000 ft and a lateral to TD at 9,000 ft (8½" hole, 10 ppg
# mud, μ 0.25, static 0.3).  The bit starts 8,850 ft in (150 ft off bottom),
# tripping in at 90 ft/min from the steady state of that trip (the hook load on
# the trip-in broomstick, ~59.7 klbf), slowing to 20 ft/min 15 ft off bottom.
# It tags TD at ~121 s (event td_tag) and the driller slacks off about 1 ft
# more (drill pipe has little stretch: ~18 klbf a foot here) and stops: the
# hook load falls by ~26 klbf, of which ~15 klbf reaches the bit (bottom probe
# tension −14.7 klbf, the hole bottom pushing up) and the lateral's friction
# holds the rest.  A pick-up at 30 ft/min takes the weight back, the string
# breaks free to the trip-out (pick-up) weight (~110 klbf) and the bit lifts
# off bottom (td_lift_off) about 6 s into it.
name: Drill pipe tripped in and tagging bottom, L-shaped well
well:
  shape: l_shape
  depth: "9000 ft"
  kickoff: "4000 ft"
  build_end: "6000 ft"
  hole_diameter: "8.5 in"
  fluid_density: "10 ppg"
string:
  - pipe: {name: drill_pipe, length: "8550 ft", od: "5 in", id: "4.276 in", weight: "19.5 lb/ft"}
  - pipe: {name: collars, length: "300 ft", od: "6.5 in", id: "2.8125 in"}
surface:
  motion:
    velocity: [["0 s", "90 ft/min"], ["93 s", "90 ft/min"], ["95 s", "20 ft/min"], ["124 s", "20 ft/min"],
               ["125 s", "0 ft/min"], ["145 s", "0 ft/min"], ["146 s", "-30 ft/min"], ["166 s", "-30 ft/min"],
               ["167 s", "0 ft/min"], ["180 s", "0 ft/min"]]
friction:
  dynamic: 0.25
  static_factor: 1.2
  sticking_velocity: "0.01 ft/min"
damping: {stiffness_proportional: "50 ms"}
initial: steady
solver:
  element_length: "100 ft"
  dt: "5 ms"
  duration: "180 s"
  output_interval: "500 ms"
