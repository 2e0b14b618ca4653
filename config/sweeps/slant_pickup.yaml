# The bundled sweep case (docs/ensembles.md): pick up a wireline toolstring in a
# 45 deg slant well, from rest to 200 ft/min in 0.5 s, for 4 s. What the sweep
# varies is the friction: the cable rests on the low side below the build, so
# the hook load during the pickup grows with friction.dynamic.
#
#   athena sweep config/sweeps/slant_pickup.yaml --vary friction.dynamic=0.15:0.35:9 \
#       --workers 2 --out runs/slant_pickup_friction --units oilfield
#
# Coarse on purpose (100 ft elements, 2 ms steps): a member costs 0.2-0.5 s
# of one core (docs/ensembles.md "What a member costs"), so the nine members
# of the grid take seconds; test/test_sweep.py runs it cut to 1.5 s.
name: Slant-well pickup, friction sweep
well:
  shape: slant
  depth: "6000 ft"
  kickoff: "1000 ft"
  build_end: "2500 ft"
  inclination: 45
  hole_diameter: "6 in"
  fluid_density: "8.6 ppg"
string:
  - cable: {name: cable, length: "5000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
bottom:
  condition: free
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["0.5 s", "-200 ft/min"], ["4 s", "-200 ft/min"]]
friction:
  dynamic: 0.25
  static_factor: 1.2
  sticking_velocity: "0.01 ft/min"
initial: rest
solver:
  element_length: "100 ft"
  dt: "2 ms"
  scheme: simple
  duration: "4 s"
  output_interval: "20 ms"
