# Following a trip (issue 10; README "Following a trip"): a wireline run into an
# S-shaped well and back out, with one-minute stops at stations.  At t = 0 a
# 770 lb toolstring hangs on 500 ft of 0.464 in cable; the rest of the cable is
# on the drum (the top section is the spooled one: surface motion pays it in and
# pulls it out, model.md §8).  The winch runs in at 250 ft/min (10 s ramps) to
# stations at 3,000, 5,500 and 7,700 ft tool depth (TD 8,000 ft), then pulls
# out with stops at 5,500 and 3,000 ft back to 530 ft: 64.5 minutes of job.
# Through the tangent the hook load runs below the static weight while going in
# and above it coming out (friction 0.25 on the wall); `athena steady` on the
# same file draws the trip-in / trip-out broomstick the dynamic run follows
# (scripts/plot_trip.py overlays them: docs/img/following_a_trip.png).
# 100 ft elements and a 20 ms step: a quasi-static job (the implicit scheme takes
# the axial wave, 9 ms across an element, in its stride); ~200,000 steps, about
# 10-15 s on one core.
name: Wireline run in and out of an S-shaped well
well:
  shape: s_shape
  depth: "8000 ft"
  kickoff: "1500 ft"
  build_end: "3000 ft"
  inclination: 35
  drop_start: "4500 ft"
  drop_end: "6000 ft"
  hole_diameter: "6 in"
  fluid_density: "8.6 ppg"
string:
  - cable: {name: cable, length: "500 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["10 s", "0 ft/min"],
               ["20 s", "250 ft/min"], ["602.8 s", "250 ft/min"], ["612.8 s", "0 ft/min"], ["672.8 s", "0 ft/min"],
               ["682.8 s", "250 ft/min"], ["1272.8 s", "250 ft/min"], ["1282.8 s", "0 ft/min"], ["1342.8 s", "0 ft/min"],
               ["1352.8 s", "250 ft/min"], ["1870.8 s", "250 ft/min"], ["1880.8 s", "0 ft/min"], ["1940.8 s", "0 ft/min"],
               ["1950.8 s", "-250 ft/min"], ["2468.8 s", "-250 ft/min"], ["2478.8 s", "0 ft/min"], ["2538.8 s", "0 ft/min"],
               ["2548.8 s", "-250 ft/min"], ["3138.8 s", "-250 ft/min"], ["3148.8 s", "0 ft/min"], ["3208.8 s", "0 ft/min"],
               ["3218.8 s", "-250 ft/min"], ["3801.6 s", "-250 ft/min"], ["3811.6 s", "0 ft/min"], ["3872 s", "0 ft/min"]]
friction:
  dynamic: 0.25
initial: rest
solver:
  element_length: "100 ft"
  dt: "20 ms"
  scheme: simple
  duration: "3872 s"
  output_interval: "2 s"
