# A short wireline fishing job (vertical well, dry): run in to a stuck fish, latch it, jar up twice.
# 8,000 ft of 0.464 in cable, a 770 lb toolstring (stem), a spring jar that fires up at 1,200 lbf
# (no down release: wireline jars down with the stem's weight, not by overpull), and a 100 lb
# pulling tool below it.  The live twin's demo well: `athena demo` runs the node on this file (its
# surface.motion is ignored live) and plays config/bags/demo_surface_motion/, which
# scripts/make_test_bags.py samples from the motion below (90 s; times of `athena simulate`):
#
#   0-1 s      at rest: the pulling tool hangs at 8,046 ft, hook load 3,506 lbf.
#   1-36 s     run in: up to 300 ft/min in 3.8 s (one period of the string's first mode, so it
#              does not ring), 300 ft/min; the tool's depth (downhole/md) and the length in the
#              hole grow ~5 ft/s, the hook load with the cable paid in (0.321 lbf per ft).
#   36-45 s    slow down to 10 ft/min over 3.8 s and creep: the pulling tool lands on the fish at
#              8,221.8 ft (~42.5 s, about 176 ft run in) and latches it: bottom.at_depth, stuck
#              there from the landing step on (event bottom_stuck); the creep to 45 s sets ~0.3 ft
#              of cable down on it (the bottom takes ~50 lbf of the hook load: the set-down weight).
#   47-55.5 s  pick up at 60 ft/min: the overpull builds through the cable's stretch (EA/L
#              ~159 lbf per ft) until the jar's 1,200 lbf: it fires (~53.5 s), strokes 12 in, hits;
#              the hook load peaks near 4,900 lbf.
#   57-66.5 s  slack off at 60 ft/min: the jar closes again (re-cocks, ~66.7 s; the rebound of the
#              closing blow trips it twice for a few ms, latched for good at ~68.0 s).
#   68-77 s    second pick-up: the jar fires again (~74.9 s).
#   78.5-88 s  slack off: re-cocked (~87.4 s, for good at ~87.5 s); at rest to 90 s.
#
# The jarring from t = 0 that this demo showed before it ran in (a fish stuck from the start):
# config/bags/jarring_stuck_fish.yaml (the benches' and the docs' jar measurements use it).
name: Wireline run to a stuck fish and jarring
well:
  shape: vertical
  depth: "8400 ft"
  hole_diameter: "6 in"
string:
  - cable: {name: cable, length: "8000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "2.125 in", id: "0.5 in", weight: "770 lb"}
  - jar: {name: jar, length: "6 ft", od: "2.125 in", id: "0.5 in", stroke: "12 in",
          up_release: "1200 lbf"}
  - fish: {name: pulling_tool, length: "10 ft", od: "2.125 in", id: "0.5 in", weight: "100 lb"}
bottom:
  condition: stuck
  at_depth: "8221.8 ft"
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["1 s", "0 ft/min"], ["4.8 s", "300 ft/min"], ["36 s", "300 ft/min"],
               ["39.8 s", "10 ft/min"], ["44 s", "10 ft/min"], ["45 s", "0 ft/min"], ["46.5 s", "0 ft/min"],
               ["47 s", "-60 ft/min"], ["55 s", "-60 ft/min"], ["55.5 s", "0 ft/min"], ["57 s", "0 ft/min"],
               ["57.5 s", "60 ft/min"], ["66 s", "60 ft/min"], ["66.5 s", "0 ft/min"], ["68 s", "0 ft/min"],
               ["68.5 s", "-60 ft/min"], ["76.5 s", "-60 ft/min"], ["77 s", "0 ft/min"],
               ["78.5 s", "0 ft/min"], ["79 s", "60 ft/min"], ["87.5 s", "60 ft/min"], ["88 s", "0 ft/min"],
               ["90 s", "0 ft/min"]]
initial: rest
solver:
  element_length: "50 ft"
  dt: "1 ms"
  scheme: simple
  duration: "90 s"
  output_interval: "20 ms"
