description: >
  Cut-in around cut-in-signalled-30m of scenarios/cut-in.yaml (ego at 100 km/h): the start gap, the cutting
  vehicle's speed (100 km/h minus the speed difference), the lane-change duration, and the turn signal on or off
  (its event at 0 s, or at 30 s: after the 7 s episode, so never lit).
ranges:
  actors.cutter.gap_m: [10.0, 50.0]
  actors.cutter.speed_kmh: [40.0, 95.0]
  actors.cutter.events[1].do.change_lane.duration_s: [1.0, 4.0]
  actors.cutter.events[0].when.time_s: {choice: [0.0, 30.0]}
