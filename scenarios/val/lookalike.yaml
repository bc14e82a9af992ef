# Validation look-alikes of everyday highway traffic that share cues with the crash families but end safely —
# overtaking traffic, a vehicle braking hard in the next lane, a lead pulling away, traffic the ego follows, a slower
# vehicle it settles behind, a stopped vehicle beside its lane and a neighbour signalling without moving (every
# highway look-alike kind of scenarios/train/), and slower traffic the ego passes in the next lane, which the
# training suites do not hold (bench/RESULTS-notes.md, "Seventh round"); run closed-loop by `make model` for model
# selection only. Its own sample seeds (75xx), disjoint from scenarios/train/, scenarios/test/ and
# scenarios/demo.yaml. A warning in any of them is a false warning.
suite: val-lookalike
description: Closed-loop validation — safe highway look-alikes (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
scenarios:
  - id: overtaken
    family: false-alarm
    description: A faster vehicle overtakes in the next lane and stays there.
    actors: [{id: fast, lane: 0, gap_m: -30, speed_kmh: 130}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7501
      ranges:
        ego.speed_kmh: [60, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [-40, -12]
        actors[0].speed_kmh: [120, 150]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: adjacent-brakes
    family: false-alarm
    description: A vehicle ahead in the next lane brakes hard to a standstill (brake lights), the ego's lane stays clear.
    actors:
      - id: side
        lane: 0
        gap_m: 30
        speed_kmh: 90
        events: [{when: {time_s: 3}, do: {brake: {decel_ms2: 6, to_speed_kmh: 0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7502
      ranges:
        ego.speed_kmh: [50, 100]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [15, 50]
        actors[0].speed_kmh: [60, 100]
        actors[0].events[0].when.time_s: [1.5, 4.5]
        actors[0].events[0].do.brake.decel_ms2: [3.5, 8.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: lead-pulls-away
    family: false-alarm
    description: A close lead accelerates away from the ego.
    actors:
      - id: lead
        lane: 1
        headway_s: 0.8
        speed_kmh: 80
        events: [{when: {time_s: 1}, do: {accelerate: {accel_ms2: 2, to_speed_kmh: 120}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7503
      ranges:
        ego.speed_kmh: [50, 80]
        actors[0].speed_kmh: [80, 100]
        actors[0].headway_s: [0.6, 1.5]
        actors[0].events[0].do.accelerate.accel_ms2: [1.5, 4.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: idm-traffic
    family: false-alarm
    description: The ego (IDM) follows a lead through background traffic.
    ego: {lane: 1, speed_kmh: 90, driver: idm}
    actors: [{id: lead, lane: 1, headway_s: 2.0, speed_kmh: 85}]
    traffic: {count: 4, x_range_m: [-40, 150]}
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7504
      ranges:
        ego.speed_kmh: [60, 110]
        actors[0].speed_kmh: [50, 100]
        actors[0].headway_s: [1.0, 3.0]
        traffic.count: [0, 6]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: follow-slow
    family: false-alarm
    description: Look-alike of CCRm — an IDM ego closes on a slower vehicle and settles behind it.
    ego: {lane: 1, speed_kmh: 80, driver: idm}
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 40}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7505
      ranges:
        ego.speed_kmh: [50, 110]
        actors[0].speed_kmh: [20, 45]
        actors[0].ttc_s: [5.0, 9.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: adjacent-stopped
    family: false-alarm
    description: Look-alike of CCRs — a stationary vehicle in the neighbouring lane, passed safely.
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7506
      ranges:
        ego.speed_kmh: [20, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [4.0, 7.0]
        actors[0].lateral_m: [-0.6, 0.6]
        actors[0].type: {choice: [car, car, truck, obstacle]}
        actors[0].parked: {choice: [true, false]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: pass-slower
    family: false-alarm
    description: Look-alike of CCRm — a slower vehicle in the neighbouring lane, closed on and passed safely.
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 40}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7508
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [4.0, 8.0]
        actors[0].speed_kmh: [5, 50]
        actors[0].lateral_m: [-0.6, 0.6]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 3]}
  - id: signal-no-move
    family: false-alarm
    description: Look-alike of cut-in — a slower neighbour ahead signals toward the ego's lane but stays in its lane.
    actors:
      - id: target
        lane: 0
        gap_m: 60
        speed_kmh: 70
        events: [{when: {time_s: 2.0}, do: {signal: {side: right, duration_s: 6}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7507
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [30, 90]
        actors[0].speed_kmh: [30, 80]
        actors[0].events[0].when.time_s: [1.0, 4.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 3]}
