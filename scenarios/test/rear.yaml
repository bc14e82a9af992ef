# Held-out test distribution of the rear-end families (CCRs, CCRm, CCRb) and their look-alikes: other sample
# seeds, wider ranges than scenarios/train/ (speeds, gaps, overlaps, decelerations), the ego in an outer lane, and
# every look equally likely. Never used for training or model selection.
suite: test-rear
description: Held-out CCRs / CCRm / CCRb rollouts and look-alikes for offline evaluation (not a regression suite).
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 2, speed_kmh: 50, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: ccrs
    family: ccrs
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 0}]
    sample:
      n: 50
      seed: 9101
      ranges:
        ego.speed_kmh: [10, 120]
        actors[0].ttc_s: [4.8, 9.0]
        actors[0].lateral_m: [-1.1, 1.1]
        actors[0].type: {choice: [car, truck, motorcycle, obstacle]}
        actors[0].parked: {choice: [true, false]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        conditions.surface: {choice: [dry, wet, snow, ice]}
        camera.pitch_deg: [0.0, 4.0]
        camera.height_m: [1.1, 1.7]
  - id: ccrm
    family: ccrm
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 20}]
    sample:
      n: 40
      seed: 9102
      ranges:
        ego.speed_kmh: [45, 130]
        actors[0].speed_kmh: [5, 45]
        actors[0].ttc_s: [4.8, 9.0]
        actors[0].lateral_m: [-1.0, 1.0]
        actors[0].type: {choice: [car, truck, motorcycle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: ccrb
    family: ccrb
    actors:
      - id: target
        lane: 2
        headway_s: 1.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 4, to_speed_kmh: 0}}}]
    sample:
      n: 50
      seed: 9103
      ranges:
        ego.speed_kmh: [35, 120]
        actors[0].speed_kmh: [35, 120]
        actors[0].headway_s: [0.6, 3.0]
        actors[0].lateral_m: [-0.9, 0.9]
        actors[0].type: {choice: [car, truck, motorcycle]}
        actors[0].events[0].when.time_s: [2.5, 6.5]
        actors[0].events[0].do.brake.decel_ms2: [1.5, 10.0]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        conditions.surface: {choice: [dry, wet, snow]}
  - id: queue-stop
    family: false-alarm
    ego: {lane: 2, speed_kmh: 50, driver: idm}
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: safe}
    sample:
      n: 25
      seed: 9104
      ranges:
        ego.speed_kmh: [10, 80]
        actors[0].ttc_s: [4.5, 9.0]
        actors[0].type: {choice: [car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: follow-braking
    family: false-alarm
    ego: {lane: 2, speed_kmh: 60, driver: idm}
    actors:
      - id: target
        lane: 2
        headway_s: 2.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 3, to_speed_kmh: 0}}}]
    expect: {baseline: safe}
    sample:
      n: 25
      seed: 9105
      ranges:
        ego.speed_kmh: [25, 100]
        actors[0].speed_kmh: [25, 100]
        actors[0].headway_s: [1.8, 4.5]
        actors[0].events[0].when.time_s: [1.5, 7.0]
        actors[0].events[0].do.brake.decel_ms2: [1.0, 4.5]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: adjacent
    family: false-alarm
    actors:
      - id: side
        lane: 1
        gap_m: 30
        speed_kmh: 0
    expect: {baseline: safe}
    sample:
      n: 30
      seed: 9106
      ranges:
        ego.speed_kmh: [15, 120]
        actors[0].gap_m: [40, 120]
        actors[0].speed_kmh: [0, 60]
        actors[0].lateral_m: [-0.8, 0.8]
        actors[0].type: {choice: [car, truck, motorcycle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
