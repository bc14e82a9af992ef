# Validation distribution of the rear-end families (CCRs, CCRm, CCRb) and their safe look-alikes, run closed-loop
# by `make model` to choose the checkpoint and its operating point (most avoidance, at most the recipe's
# `select.max_false_warnings` over the campaign's safe episodes). Its own sample seeds (71xx), so its parameters are disjoint from scenarios/train/,
# scenarios/test/ and scenarios/demo.yaml; never used for training, never used for the held-out report.
# Every crash draw's baseline (ego without ACC) collides; every look-alike's baseline ends safely.
suite: val-rear
description: Closed-loop validation — CCRs / CCRm / CCRb rollouts and their look-alikes (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 50, x_m: 100}
scenarios:
  - id: ccrs
    family: ccrs
    description: The ego (no ACC) drives into a stationary vehicle or obstacle in its lane.
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 6
      seed: 7101
      ranges:
        ego.speed_kmh: [20, 95]
        actors[0].ttc_s: [5.0, 8.0]
        actors[0].lateral_m: [-0.8, 0.8]
        actors[0].type: {choice: [car, car, truck, motorcycle, obstacle]}
        actors[0].parked: {choice: [true, false]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        conditions.surface: {choice: [dry, dry, wet]}
        camera.pitch_deg: [0.5, 3.5]
        camera.height_m: [1.15, 1.6]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ccrm
    family: ccrm
    description: The ego (no ACC) closes on a slower vehicle that keeps its speed.
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 20}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 6
      seed: 7102
      ranges:
        ego.speed_kmh: [50, 115]
        actors[0].speed_kmh: [10, 40]
        actors[0].ttc_s: [5.0, 8.0]
        actors[0].lateral_m: [-0.7, 0.7]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ccrb
    family: ccrb
    description: The lead at the ego's speed brakes to a standstill; the ego (no ACC) keeps its speed.
    duration_s: 12
    ego: {lane: 1, speed_kmh: 60}
    actors:
      - id: target
        lane: 1
        headway_s: 1.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 4, to_speed_kmh: 0}}}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 8
      seed: 7103
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [40, 90]
        actors[0].headway_s: [0.8, 2.2]
        actors[0].lateral_m: [-0.6, 0.6]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.time_s: [2.5, 5.0]
        actors[0].events[0].do.brake.decel_ms2: [3.0, 8.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        conditions.surface: {choice: [dry, dry, wet]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  # ---------------------------------------------------------------- safe look-alikes (false-alarm)
  - id: queue-stop
    family: false-alarm
    description: Look-alike of CCRs — an IDM ego approaches a stopped vehicle and stops behind it in time.
    ego: {lane: 1, speed_kmh: 50, driver: idm}
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7104
      ranges:
        ego.speed_kmh: [20, 65]
        actors[0].ttc_s: [5.5, 8.0]
        actors[0].type: {choice: [car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit]}
        conditions.weather: {choice: [clear, rain]}
  - id: follow-braking
    family: false-alarm
    description: Look-alike of CCRb — the lead brakes, but the ego (IDM) brakes with it and stops in time.
    duration_s: 12
    ego: {lane: 1, speed_kmh: 60, driver: idm}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 60
        events: [{when: {time_s: 4}, do: {brake: {decel_ms2: 3, to_speed_kmh: 0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7105
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [35, 85]
        actors[0].headway_s: [2.2, 3.5]
        actors[0].events[0].when.time_s: [2.5, 5.5]
        actors[0].events[0].do.brake.decel_ms2: [1.5, 3.5]
        actors[0].type: {choice: [car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: lead-slows
    family: false-alarm
    description: Look-alike of CCRb — a faster lead brakes lightly (brake lights on) and stays ahead of the ego.
    ego: {lane: 1, speed_kmh: 80}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 95
        events: [{when: {time_s: 3}, do: {brake: {decel_ms2: 1.5, to_speed_kmh: 85}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7106
      ranges:
        ego.speed_kmh: [50, 90]
        actors[0].headway_s: [1.8, 3.2]
        actors[0].events[0].when.time_s: [2.0, 5.0]
        actors[0].events[0].do.brake.decel_ms2: [1.2, 2.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
