# Coiled tubing run into a horizontal well until helical lock-up: 2" × 0.156"
# CT with a 20 ft, 200 lb tool, vertical to the kickoff at 2,000 ft, a 6°/100 ft
# build to 90° at 3,500 ft, then horizontal to TD at 15,000 ft in a 6" hole,
# sea water (8.6 ppg), μ 0.3 (static 0.36).  5,500 ft in the hole at t = 0,
# running in at 100 ft/min from the steady state of that run.  The horizontal
# drag grows with the helical buckling contact r_c·F²/(4EI): the surface
# weight falls through zero into snubbing near 6,100 ft, the tool stops at
# ~6,170 ft while the injector still pushes (athena steady's lock-up depth at
# this mesh: 6,211 ft, steady.lockup_depth), and the injector stops at 410 s.
# With no injector force limit in the model, pushing on past lock-up crushes
# the tubing above the stopped tool (tens of thousands of lbf per foot).
name: Coiled tubing run to helical lock-up in a horizontal well
well:
  shape: l_shape
  depth: "15000 ft"
  kickoff: "2000 ft"
  build_end: "3500 ft"
  hole_diameter: "6 in"
  fluid_density: "8.6 ppg"
string:
  - pipe: {name: coiled_tubing, length: "5480 ft", od: "2 in", id: "1.688 in"}
  - tool: {name: toolstring, length: "20 ft", od: "2.875 in", id: "1 in", weight: "200 lb"}
surface:
  motion:
    velocity: [["0 s", "100 ft/min"], ["400 s", "100 ft/min"], ["410 s", "0 ft/min"], ["440 s", "0 ft/min"]]
friction:
  dynamic: 0.3
  static: 0.36
  sticking_velocity: "0.01 ft/min"
damping: {stiffness_proportional: "50 ms"}   # damps the ringing of the moving mesh; no drag at uniform motion
initial: steady
solver:
  element_length: "100 ft"
  dt: "5 ms"
  duration: "440 s"
  output_interval: "1 s"
