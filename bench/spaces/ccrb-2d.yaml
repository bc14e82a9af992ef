description: "CCRb (2026), dry, 1 s headway - ego and target speed together against the target deceleration."
ranges:
  ego.speed_kmh|actors.target.speed_kmh: [30.0, 80.0]
  actors.target.events[0].do.brake.decel_ms2: [2.0, 9.0]
