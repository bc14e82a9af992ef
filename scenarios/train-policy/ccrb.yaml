# Fresh draws of scenarios/train/ccrb.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 3 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: Car-to-Car Rear braking — the lead brakes in front of an ego without ACC — and the safe
# look-alikes where the lead's brake lights come on but nothing happens (light braking, an IDM ego that follows).
suite: policy-train-ccrb
description: Randomised CCRb rollouts and braking-lead look-alikes, for clip generation (not a regression suite).
defaults:
  duration_s: 12
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 60, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: ccrb
    family: ccrb
    description: Lead at the ego's speed brakes to a standstill (or a low speed); the ego keeps its speed.
    ego: {lane: 1, speed_kmh: 60}
    actors:
      - id: target
        lane: 1
        headway_s: 1.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 4, to_speed_kmh: 0}}}]
    sample:
      n: 130
      seed: 60201
      ranges:
        ego.speed_kmh: [40, 95]
        actors[0].speed_kmh: [50, 110]
        actors[0].headway_s: [0.8, 2.5]
        actors[0].lateral_m: [-0.7, 0.7]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.time_s: [4.0, 7.0]
        actors[0].events[0].do.brake.decel_ms2: [2.0, 9.0]
        actors[0].events[0].do.brake.to_speed_kmh: {choice: [0, 0, 0, 10, 20]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        conditions.surface: {choice: [dry, dry, wet, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: lead-slows
    family: false-alarm
    description: Look-alike of CCRb — the lead brakes lightly to a lower speed and stays ahead of the ego.
    ego: {lane: 1, speed_kmh: 80}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 90
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 1.5, to_speed_kmh: 80}}}]
    expect: {baseline: safe}
    sample:
      n: 60
      seed: 60202
      ranges:
        ego.speed_kmh: [40, 100]
        actors[0].headway_s: [1.5, 3.5]
        actors[0].events[0].when.time_s: [2.0, 6.0]
        actors[0].events[0].do.brake.decel_ms2: [1.2, 3.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: follow-braking
    family: false-alarm
    description: Look-alike of CCRb — the lead brakes hard, but the ego (IDM) brakes with it and stops in time.
    ego: {lane: 1, speed_kmh: 60, driver: idm}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 3, to_speed_kmh: 0}}}]
    expect: {baseline: safe}
    sample:
      n: 70
      seed: 60203
      ranges:
        ego.speed_kmh: [30, 90]
        actors[0].speed_kmh: [30, 90]
        actors[0].headway_s: [2.0, 4.0]
        actors[0].events[0].when.time_s: [2.0, 6.0]
        actors[0].events[0].do.brake.decel_ms2: [1.5, 4.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
