# Training distribution: the collision boundary of cut-in and CCRb. The same scripted manoeuvres as the crash
# families, with a cruising (no-ACC) ego, over ranges that straddle the boundary: a neighbour that cuts in at a gap
# and speed deficit the ego may or may not close before the episode ends, a lead that brakes and then speeds up
# again before or after the ego reaches it. The episodes last 14 s, so that few safe draws end still closing (they
# would collide later: 3 of the 101 safe draws end with a time to contact under 4 s). About half of the draws collide and half miss, by margins from metres
# to centimetres, and the clips are labelled by the simulated outcome (`testbed dataset generate`), not by `expect`
# (nominal here). The near misses of scenarios/train/near-miss.yaml are an attentive driver's; these are the
# crash families' own, where only the kinematics decide — what a warning has to tell apart to stay quiet on near
# misses (bench/RESULTS-notes.md, "Eleventh round"). Own sample seeds (87xx), disjoint from scenarios/val/,
# scenarios/test/ and scenarios/demo.yaml.
suite: train-boundary
description: Randomised cut-in and CCRb draws across the collision boundary, labelled by outcome, for clip generation (not a regression suite).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 14
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: cut-in-boundary-signal
    family: cut-in
    description: A neighbour at about the ego's speed signals and cuts in ahead; its gap and speed deficit decide
      whether the ego reaches it.
    actors:
      - id: target
        lane: 0
        gap_m: 30
        speed_kmh: 80
        events:
          - {when: {time_s: 0.5}, do: {signal: {side: right, duration_s: 5}}}
          - {when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    sample:
      n: 60
      seed: 8701
      ranges:
        ego.speed_kmh: [70, 115]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [8, 45]
        actors[0].speed_kmh: [45, 105]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[1].when.time_s: [1.0, 3.5]
        actors[0].events[1].do.change_lane.duration_s: [1.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-boundary-silent
    family: cut-in
    description: A neighbour at about the ego's speed cuts in ahead without signalling; its gap and speed deficit
      decide whether the ego reaches it.
    actors:
      - id: target
        lane: 0
        gap_m: 30
        speed_kmh: 80
        events: [{when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}]
    sample:
      n: 40
      seed: 8702
      ranges:
        ego.speed_kmh: [70, 115]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [8, 45]
        actors[0].speed_kmh: [45, 105]
        actors[0].type: {choice: [car, car, truck]}
        actors[0].events[0].when.time_s: [1.0, 3.5]
        actors[0].events[0].do.change_lane.duration_s: [1.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ccrb-boundary
    family: ccrb
    description: The lead at the ego's speed brakes, then speeds up again; its deceleration, the speed it reaches and
      when it recovers decide whether the ego reaches it.
    ego: {lane: 1, speed_kmh: 60}
    actors:
      - id: target
        lane: 1
        headway_s: 1.5
        speed_kmh: 60
        events:
          - {when: {time_s: 3}, do: {brake: {decel_ms2: 4, to_speed_kmh: 20}}}
          - {when: {time_s: 5}, do: {accelerate: {accel_ms2: 2.5, to_speed_kmh: 130}}}
    sample:
      n: 100
      seed: 8703
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [40, 100]
        actors[0].headway_s: [0.8, 3.0]
        actors[0].lateral_m: [-0.7, 0.7]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.time_s: [2.0, 4.0]
        actors[0].events[0].do.brake.decel_ms2: [2.0, 8.0]
        actors[0].events[0].do.brake.to_speed_kmh: [0, 40]
        actors[0].events[1].when.time_s: [4.5, 8.0]
        actors[0].events[1].do.accelerate.accel_ms2: [1.5, 3.5]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        conditions.surface: {choice: [dry, dry, wet, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
