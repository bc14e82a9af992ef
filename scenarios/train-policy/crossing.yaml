# Fresh draws of scenarios/train/crossing.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 4 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: straight crossing path at a 4-way intersection. A vehicle waiting at the stop line of a
# side road pulls out when the ego gets close; depending on the draw it hits the ego, crosses just ahead of it,
# or passes behind it — so this file yields positives and near-miss negatives alike.
suite: policy-train-crossing
description: Randomised crossing-path rollouts (collisions and near misses), for clip generation (not a regression suite).
defaults:
  duration_s: 12
  road: {kind: intersection, lanes: 1}
  ego: {speed_kmh: 40, distance_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: crossing-slow
    family: crossing
    description: A side-road vehicle pulls out across the path of a slow ego when it is gap_m_below away.
    ego: {speed_kmh: 30, distance_m: 55}
    actors:
      - &crosser
        id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 30}, do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}}]
    sample:
      n: 75
      seed: 60401
      ranges:
        ego.speed_kmh: [22, 36]
        ego.distance_m: [40, 75]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [11, 20]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [8, 35]
        actors[0].events[0].do.cross.speed_kmh: [15, 45]
        actors[0].events[0].do.cross.accel_ms2: [1.5, 5.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: crossing-fast
    family: crossing
    description: A side-road vehicle pulls out across the path of a faster ego when it is gap_m_below away.
    ego: {speed_kmh: 45, distance_m: 85}
    actors: [*crosser]
    sample:
      n: 75
      seed: 60402
      ranges:
        ego.speed_kmh: [38, 55]
        ego.distance_m: [60, 110]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [11, 20]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [15, 50]
        actors[0].events[0].do.cross.speed_kmh: [20, 50]
        actors[0].events[0].do.cross.accel_ms2: [2.0, 5.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: crossing-early
    family: false-alarm
    description: Look-alike of crossing — the side-road vehicle crosses well before the ego arrives.
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 90}, do: {cross: {speed_kmh: 40, accel_ms2: 3.0}}}]
    expect: {baseline: safe}
    sample:
      n: 50
      seed: 60402
      ranges:
        ego.speed_kmh: [25, 50]
        ego.distance_m: [50, 100]
        actors[0].approach: {choice: [left, right]}
        actors[0].events[0].when.gap_m_below: [75, 110]
        actors[0].events[0].do.cross.speed_kmh: [30, 50]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: oncoming-pass
    family: false-alarm
    description: Look-alike of crossing — oncoming traffic goes straight through and passes the ego.
    actors:
      - {id: oncoming, approach: oncoming, distance_m: 100, speed_kmh: 40}
    expect: {baseline: safe}
    sample:
      n: 40
      seed: 60403
      ranges:
        ego.speed_kmh: [25, 50]
        ego.distance_m: [50, 100]
        actors[0].distance_m: [60, 140]
        actors[0].speed_kmh: [25, 55]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
