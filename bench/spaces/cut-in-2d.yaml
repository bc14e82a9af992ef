description: "Cut-in, signalled, 2 s lane change - the start gap against the cutting vehicle speed."
ranges:
  actors.cutter.gap_m: [10.0, 50.0]
  actors.cutter.speed_kmh: [40.0, 95.0]
