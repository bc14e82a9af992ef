# Validation look-alikes of everyday highway traffic that share cues with the crash families but end safely —
# overtaking traffic and a vehicle braking hard in the next lane; run closed-loop by `make model` for model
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
      n: 2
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
      n: 2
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
