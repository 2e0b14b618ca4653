# Yo-yo of a tool string on cable in a vertical well: the winch runs the
# cable down and up (a 1 s period sine-like velocity profile) with a 770 lb
# toolstring hanging free. The cable-plus-tool spring-mass rings at its
# first-mode period; the cablehead tension swings around the tool's weight.
name: Wireline yo-yo in a vertical well
well:
  shape: vertical
  depth: "12000 ft"
  hole_diameter: "6 in"
string:
  - cable: {name: cable, length: "10000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
bottom:
  condition: free
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["0.5 s", "200 ft/min"], ["1.5 s", "-200 ft/min"],
               ["2.5 s", "200 ft/min"], ["3.5 s", "-200 ft/min"], ["4 s", "0 ft/min"]]
initial: rest
solver:
  element_length: "50 ft"
  dt: "1 ms"
  scheme: forward   # the ring-down is the point: simple would add ω²·dt of damping (docs/schemes.md)
  duration: "12 s"
  output_interval: "10 ms"
