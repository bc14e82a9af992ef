# Held-out test distribution of crossing paths and their look-alikes: other sample seeds and wider ranges than
# scenarios/train/crossing.yaml (slower and faster crossers, trucks, every look equally likely).
suite: test-crossing
description: Held-out crossing-path rollouts and look-alikes for offline evaluation (not a regression suite).
defaults:
  duration_s: 12
  road: {kind: intersection, lanes: 1}
  ego: {speed_kmh: 40, distance_m: 70}
  expect: {baseline: collision}
scenarios:
  - id: crossing
    family: crossing
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 30}, do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}}]
    sample:
      n: 60
      seed: 9401
      ranges:
        ego.speed_kmh: [20, 60]
        ego.distance_m: [45, 110]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [10, 24]
        actors[0].type: {choice: [car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [8, 55]
        actors[0].events[0].do.cross.speed_kmh: [10, 60]
        actors[0].events[0].do.cross.accel_ms2: [1.0, 6.0]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: oncoming-pass
    family: false-alarm
    actors:
      - {id: oncoming, approach: oncoming, distance_m: 100, speed_kmh: 40}
    expect: {baseline: safe}
    sample:
      n: 20
      seed: 9403
      ranges:
        ego.speed_kmh: [20, 60]
        ego.distance_m: [45, 110]
        actors[0].distance_m: [40, 150]
        actors[0].speed_kmh: [20, 65]
        actors[0].type: {choice: [car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
