description: >
  CCRb (2026) around ccrb2026-50kmh-lat0m of scenarios/ccr.yaml within the protocol's own ranges: ego and target
  speed together over the 2026 grid (30-80 km/h), the robustness layer's time headway 1 s +- 0.5 s and target
  deceleration 4 +- 2 m/s2, on a dry or wet road (the protocol tests dry; wet is the nearest real condition).
ranges:
  ego.speed_kmh|actors.target.speed_kmh: [30.0, 80.0]
  actors.target.headway_s: [0.5, 1.5]
  actors.target.events[0].do.brake.decel_ms2: [2.0, 6.0]
  conditions.surface: {choice: [dry, wet]}
