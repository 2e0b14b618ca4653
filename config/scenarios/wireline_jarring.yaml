# Wireline jarring, one blow: the jarring well and toolstring of the live twin's benches
# (config/bags/jarring_stuck_fish.yaml, the demo's before it ran in) on 2,000 ft of cable instead of
# 8,000 ft, so the jar's up-release (1,200 lbf) is reached after ~2 s of pickup
# instead of ~9 s.  The pickup ramps to 60 ft/min over 1 s (longer than the
# cable's 0.35 s wave round trip, so the cable hardly rings and the firing time
# does not depend on dt or scheme); the jar fires at ~2.139 s, strokes 12 in
# freely in 0.236 s and hits at ~2.375 s at 2.26 m/s (7.4 ft/s).
#
# Why the refine window: the blow rings the lumped toolstring against the
# jar's 6 ft of steel (k = EA/L = 2.4e8 N/m) at ω ≈ 900 rad/s, and the jar's
# bottom node against the fish at ≈ 3,300 rad/s.  The firing and impact
# *times* are right at 1 ms (they are set by the ~0.24 s free travel), the
# impact *peak* is not: 265 kN at 1 ms, 342 at 0.25 ms, 397–400 kN at
# 0.0625–0.03125 ms (`forward`; `simple` damps the mode at ω²·dt and is lower
# still).  The peak needs dt ≲ 0.0625 ms (ω·dt ≲ 0.06 for the 900 rad/s
# mode) for 1%, so only the 30 ms around the impact steps at that dt.
# docs/physics-notes.md, "Jar impact needs a resolved impact mode";
# test/test_jar_convergence.py checks the numbers.
name: Wireline jarring, one blow (resolved impact)
well:
  shape: vertical
  depth: "2100 ft"
  hole_diameter: "6 in"
string:
  - cable: {name: cable, length: "2000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "2.125 in", id: "0.5 in", weight: "770 lb"}
  - jar: {name: jar, length: "6 ft", od: "2.125 in", id: "0.5 in", stroke: "12 in",
          up_release: "1200 lbf", down_release: "6000 lbf"}
  - fish: {name: fish, length: "10 ft", od: "2.125 in", id: "0.5 in", weight: "100 lb"}
bottom:
  condition: stuck
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["1 s", "-60 ft/min"], ["3 s", "-60 ft/min"]]
initial: rest
solver:
  element_length: "50 ft"
  dt: "1 ms"
  scheme: forward
  duration: "3 s"
  # The blow: 10 ms before to 20 ms after the impact (2.375 s).
  refine: [{from: "2.365 s", to: "2.395 s", dt: "0.0625 ms"}]
  # Every step (1 ms; the window's steps are not sampled finer: read the peak
  # from jar_events/extremes or run the Python API with a finer interval).
  output_interval: "1 ms"
