# Working tension down to a stuck tool in a 16,000 ft S-shaped well:
# pick up 100 ft, lower 25 ft, pick up to 100 ft, lower 6.25 ft, pick up to
# 100 ft (surface position, 50 ft/min, 10 s pauses; sticking velocity
# 0.01 ft/min). The paper reports the tool tension rising from 5,500 to
# 7,150 lbf; here the first pickup leaves ~7,260 lbf at the cablehead and
# working the line does not change it: the slack-offs reverse the friction
# only down to ~10,700 ft and each pickup rebuilds the same sliding profile
# (docs/physics-notes.md, "Working tension down").
name: Working tension down to a stuck tool, S-shaped well
well:
  shape: s_shape
  depth: "16000 ft"
  kickoff: "2000 ft"
  build_end: "4000 ft"
  inclination: 40
  drop_start: "9000 ft"
  drop_end: "12000 ft"
  hole_diameter: "6 in"
  fluid_density: "8.6 ppg"
string:
  - cable: {name: cable, length: "15970 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
bottom:
  condition: stuck
surface:
  motion:
    position: [["0 s", "0 ft"], ["120 s", "-100 ft"], ["130 s", "-100 ft"], ["160 s", "-75 ft"],
               ["170 s", "-75 ft"], ["200 s", "-100 ft"], ["210 s", "-100 ft"], ["217.5 s", "-93.75 ft"],
               ["227.5 s", "-93.75 ft"], ["235 s", "-100 ft"], ["245 s", "-100 ft"]]
friction:
  dynamic: 0.25
  static: 0.30
  sticking_velocity: "0.01 ft/min"
initial: rest
solver:
  element_length: "200 ft"   # quasi-static job: coarse mesh and step are enough
  dt: "5 ms"
  scheme: simple
  duration: "245 s"
  output_interval: "100 ms"
