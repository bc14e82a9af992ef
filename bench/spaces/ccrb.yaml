description: >
  CCRb (2026) around ccrb2026-50kmh-lat0m of scenarios/ccr.yaml: ego and target speed together, time headway,
  the target's deceleration, the road surface.
ranges:
  ego.speed_kmh|actors.target.speed_kmh: [30.0, 80.0]
  actors.target.headway_s: [0.6, 2.0]
  actors.target.events[0].do.brake.decel_ms2: [2.0, 9.0]
  conditions.surface: {choice: [dry, wet, snow, ice]}
