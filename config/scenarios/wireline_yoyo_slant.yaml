# Yo-yo of a wireline tool string in a 45° slant well, Coulomb friction only
# (μd 0.25, no stick-slip). Compare with wireline_yoyo_slant_stick_slip.yaml.
name: Wireline yo-yo in a 45 deg slant well (no stick-slip)
well:
  shape: slant
  depth: "10000 ft"
  kickoff: "1000 ft"
  build_end: "2500 ft"
  inclination: 45
  hole_diameter: "6 in"
  fluid_density: "8.6 ppg"
string:
  - cable: {name: cable, length: "9000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
bottom:
  condition: free
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["0.5 s", "-200 ft/min"], ["1.5 s", "200 ft/min"],
               ["2.5 s", "-200 ft/min"], ["3.5 s", "200 ft/min"], ["4 s", "0 ft/min"]]
friction:
  dynamic: 0.25
  sticking_velocity: "0.01 ft/min"
initial: rest
solver:
  element_length: "50 ft"
  dt: "1 ms"
  scheme: forward   # the ring-down is the point: simple would add ω²·dt of damping (docs/schemes.md)
  duration: "10 s"
  output_interval: "10 ms"
