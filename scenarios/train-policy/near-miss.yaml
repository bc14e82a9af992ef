# Fresh draws of scenarios/train/near-miss.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 3 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: near misses of the crash families — draws whose baselines end safely but close. A side-road
# vehicle that clears the junction just ahead of the ego, a neighbour that cuts in at a short gap ahead of an
# attentive (IDM) ego, a lead that brakes hard in front of an IDM ego that brakes with it. The model has to learn
# that a developing threat the driver is already handling is not an accident; the clips are labelled by the
# simulated outcome (`testbed dataset generate`), not by `expect`, so a draw that does collide is a positive.
# Own sample seeds (86xx), disjoint from scenarios/val/, scenarios/test/ and scenarios/demo.yaml.
suite: policy-train-near-miss
description: Randomised near misses of crossing, cut-in and CCRb, for clip generation (not a regression suite).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10
  expect: {baseline: safe}
scenarios:
  - id: crossing-clears
    family: false-alarm
    description: Near miss of crossing — the side-road vehicle pulls out early and clears the ego's path first.
    duration_s: 12
    road: {kind: intersection, lanes: 1}
    ego: {speed_kmh: 40, distance_m: 80}
    actors:
      - id: target
        approach: left
        distance_m: 15
        speed_kmh: 0
        events: [{when: {gap_m_below: 65}, do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}}]
    sample:
      n: 60
      seed: 68601
      ranges:
        ego.speed_kmh: [25, 60]
        ego.distance_m: [70, 110]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [12.0, 18.0]
        actors[0].events[0].when.gap_m_below: [55, 90]
        actors[0].events[0].do.cross.speed_kmh: [24, 40]
        actors[0].events[0].do.cross.accel_ms2: [2.0, 4.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-idm
    family: false-alarm
    description: Near miss of cut-in — a slower neighbour signals and cuts in ahead; the ego (IDM) brakes and
      settles behind it.
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 90, x_m: 100, driver: idm}
    actors:
      - id: target
        lane: 0
        gap_m: 45
        speed_kmh: 70
        events:
          - {when: {time_s: 1.0}, do: {signal: {side: right, duration_s: 4}}}
          - {when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    sample:
      n: 60
      seed: 68602
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [30, 65]
        actors[0].speed_kmh: [50, 95]
        actors[0].events[1].when.time_s: [1.2, 3.5]
        actors[0].events[1].do.change_lane.duration_s: [1.2, 3.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: hard-brake-idm
    family: false-alarm
    description: Near miss of CCRb — the lead brakes hard; the ego (IDM) brakes with it and stops behind it.
    duration_s: 12
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 60, x_m: 100, driver: idm}
    actors:
      - id: target
        lane: 1
        headway_s: 2.0
        speed_kmh: 60
        events: [{when: {time_s: 3}, do: {brake: {decel_ms2: 4, to_speed_kmh: 0}}}]
    sample:
      n: 60
      seed: 68603
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [30, 100]
        actors[0].headway_s: [1.5, 3.0]
        actors[0].events[0].when.time_s: [2.0, 6.0]
        actors[0].events[0].do.brake.decel_ms2: [2.5, 6.0]
        actors[0].events[0].do.brake.to_speed_kmh: {choice: [0, 0, 0, 15]}
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
