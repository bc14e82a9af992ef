# Validation distribution of straight crossing paths at a 4-way intersection and their safe look-alikes; run
# closed-loop by `make model` for model selection only. Its own sample seeds (74xx), disjoint from
# scenarios/train/, scenarios/test/ and scenarios/demo.yaml.
# Crash draws: the side-road vehicle pulls out when the ego is about 3.6 s from it (the trigger gap in metres is
# linked to the ego's speed in km/h) and its start distance, acceleration and speed are drawn so that it reaches
# the ego's path as the ego does, so every draw's baseline collides (ranges checked on 200 draws); every
# look-alike's baseline ends safely.
suite: val-crossing
description: Closed-loop validation — crossing-path collisions and intersection look-alikes (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 12
  road: {kind: intersection, lanes: 1}
  ego: {speed_kmh: 40, distance_m: 80}
scenarios:
  - id: crossing-left
    family: crossing
    description: A vehicle waiting at the side road on the left pulls out across the ego's path.
    actors:
      - id: target
        approach: left
        distance_m: 15
        speed_kmh: 0
        events: [{when: {gap_m_below: 40}, do: {cross: {speed_kmh: 26, accel_ms2: 2.6}}}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 4
      seed: 7401
      ranges:
        ego.speed_kmh|actors[0].events[0].when.gap_m_below: [30, 55]
        ego.distance_m: [65, 100]
        actors[0].distance_m: [14.0, 15.6]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].do.cross.speed_kmh: [22, 30]
        actors[0].events[0].do.cross.accel_ms2: [2.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        conditions.surface: {choice: [dry, dry, wet]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: crossing-right
    family: crossing
    description: A vehicle waiting at the side road on the right pulls out across the ego's path.
    actors:
      - id: target
        approach: right
        distance_m: 17
        speed_kmh: 0
        events: [{when: {gap_m_below: 40}, do: {cross: {speed_kmh: 26, accel_ms2: 2.6}}}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 4
      seed: 7402
      ranges:
        ego.speed_kmh|actors[0].events[0].when.gap_m_below: [30, 55]
        ego.distance_m: [65, 100]
        actors[0].distance_m: [16.5, 18.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].do.cross.speed_kmh: [22, 30]
        actors[0].events[0].do.cross.accel_ms2: [2.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        conditions.surface: {choice: [dry, dry, wet]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  # ---------------------------------------------------------------- safe look-alikes (false-alarm)
  - id: crossing-early
    family: false-alarm
    description: Look-alike of crossing — the side-road vehicle crosses well before the ego arrives.
    ego: {speed_kmh: 40, distance_m: 100}
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 90}, do: {cross: {speed_kmh: 40, accel_ms2: 3.0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 3
      seed: 7403
      ranges:
        ego.speed_kmh: [30, 50]
        ego.distance_m: [95, 115]
        actors[0].approach: {choice: [left, right]}
        actors[0].events[0].when.gap_m_below: [80, 90]
        actors[0].events[0].do.cross.speed_kmh: [35, 50]
        actors[0].type: {choice: [car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: crossing-creeps
    family: false-alarm
    description: Look-alike of crossing — the side-road vehicle creeps past its stop line as the ego approaches,
      then stops well short of the ego's path (its front at least 6 m from the junction centre).
    actors:
      - id: target
        approach: right
        distance_m: 16
        speed_kmh: 0
        events:
          - {when: {gap_m_below: 45}, do: {cross: {speed_kmh: 8, accel_ms2: 2.0}}}
          - {when: {gap_m_below: 25}, do: {brake: {decel_ms2: 5.0}}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7404
      ranges:
        ego.speed_kmh: [30, 50]
        ego.distance_m: [60, 90]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [15, 18]
        actors[0].events[0].when.gap_m_below: [35, 50]
        actors[0].events[1].when.gap_m_below: [20, 28]
        actors[0].events[0].do.cross.accel_ms2: [1.5, 2.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: crossing-behind
    family: false-alarm
    description: Look-alike of crossing — the side-road vehicle pulls out just as the ego reaches the junction and
      passes behind it.
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 8}, do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 3
      seed: 7405
      ranges:
        ego.speed_kmh: [30, 50]
        ego.distance_m: [55, 85]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [13, 17]
        actors[0].events[0].when.gap_m_below: [5, 12]
        actors[0].events[0].do.cross.accel_ms2: [2.0, 3.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: oncoming-pass
    family: false-alarm
    description: Look-alike of crossing — oncoming traffic goes straight through and passes the ego.
    actors:
      - {id: oncoming, approach: oncoming, distance_m: 100, speed_kmh: 40}
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7406
      ranges:
        ego.speed_kmh: [25, 50]
        ego.distance_m: [50, 100]
        actors[0].distance_m: [60, 140]
        actors[0].speed_kmh: [25, 55]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 3]}
