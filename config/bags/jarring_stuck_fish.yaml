# Wireline jarring on a stuck fish (vertical well): 8,000 ft of 0.464 in cable,
# a 770 lb toolstring with a mechanical jar, the fish below it stuck from t = 0.  Picking
# up builds overpull through the cable's stretch until the jar's up-release
# force is reached; the jar fires, travels its stroke and hits; slacking off
# closes (re-cocks) it.  Two cycles of 60 ft/min: pick up ~8 ft, hold, slack off ~8.5 ft,
# hold; 60 s.  This was the live demo's well until the demo ran in first (issue 10:
# config/bags/demo_wireline_jarring.yaml); kept unchanged as the jarring reference of
# bench/bench_twin.py, bench_memory.py and bench_forecast.py, of `athena forecast` in the
# README ("Looking ahead") and of the jar measurements in docs/physics-notes.md §6 and
# docs/schemes.md ("Known dependence").
name: Wireline jarring on a stuck fish
well:
  shape: vertical
  depth: "8100 ft"
  hole_diameter: "6 in"
string:
  - cable: {name: cable, length: "8000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
  - tool: {name: toolstring, length: "30 ft", od: "2.125 in", id: "0.5 in", weight: "770 lb"}
  - jar: {name: jar, length: "6 ft", od: "2.125 in", id: "0.5 in", stroke: "12 in",
          up_release: "1200 lbf", down_release: "6000 lbf"}
  - fish: {name: fish, length: "10 ft", od: "2.125 in", id: "0.5 in", weight: "100 lb"}
bottom:
  condition: stuck
surface:
  motion:
    velocity: [["0 s", "0 ft/min"], ["2 s", "0 ft/min"], ["2.5 s", "-60 ft/min"], ["10.5 s", "-60 ft/min"],
               ["11 s", "0 ft/min"], ["14 s", "0 ft/min"], ["14.5 s", "60 ft/min"], ["23 s", "60 ft/min"],
               ["23.5 s", "0 ft/min"], ["32 s", "0 ft/min"], ["32.5 s", "-60 ft/min"], ["40.5 s", "-60 ft/min"],
               ["41 s", "0 ft/min"], ["44 s", "0 ft/min"], ["44.5 s", "60 ft/min"], ["53 s", "60 ft/min"],
               ["53.5 s", "0 ft/min"], ["60 s", "0 ft/min"]]
initial: rest
solver:
  element_length: "50 ft"
  dt: "1 ms"
  scheme: simple
  duration: "60 s"
  output_interval: "20 ms"
