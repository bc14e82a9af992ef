# Fresh draws of scenarios/train/lookalike.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 4 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# One kind more than the original: slower traffic the ego passes in the next lane (`pass-slower`, the
# look-alike kind scenarios/val/ holds and scenarios/train/ does not; here with its own seed), where policies
# trained without it braked on val.
#
# The header of the original follows.
# Training distribution: everyday highway scenes that share cues with the crash families but end safely —
# overtaking traffic, a braking vehicle in the next lane, a lead pulling away, dense background traffic.
suite: policy-train-lookalike
description: Randomised safe highway rollouts that look like the crash families, for clip generation (not a regression suite).
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
  expect: {baseline: safe}
scenarios:
  - id: overtaken
    family: false-alarm
    description: A faster car overtakes in the next lane and stays there.
    actors: [{id: fast, lane: 0, gap_m: -30, speed_kmh: 130}]
    sample:
      n: 40
      seed: 60501
      ranges:
        ego.speed_kmh: [50, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [-40, -15]
        actors[0].speed_kmh: [115, 150]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: adjacent-brakes
    family: false-alarm
    description: A vehicle ahead in the next lane brakes hard (brake lights), the ego's lane stays clear.
    actors:
      - id: side
        lane: 0
        gap_m: 30
        speed_kmh: 90
        events: [{when: {time_s: 3}, do: {brake: {decel_ms2: 6, to_speed_kmh: 0}}}]
    sample:
      n: 50
      seed: 60502
      ranges:
        ego.speed_kmh: [40, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [15, 60]
        actors[0].speed_kmh: [50, 110]
        actors[0].events[0].when.time_s: [1.5, 5.0]
        actors[0].events[0].do.brake.decel_ms2: [3.0, 8.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: lead-pulls-away
    family: false-alarm
    description: A close lead accelerates away from the ego.
    actors:
      - id: lead
        lane: 1
        headway_s: 0.8
        speed_kmh: 80
        events: [{when: {time_s: 1}, do: {accelerate: {accel_ms2: 2, to_speed_kmh: 120}}}]
    sample:
      n: 40
      seed: 60503
      ranges:
        ego.speed_kmh: [50, 80]
        actors[0].speed_kmh: [80, 100]
        actors[0].headway_s: [0.6, 1.5]
        actors[0].events[0].do.accelerate.accel_ms2: [1.5, 4.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: idm-traffic
    family: false-alarm
    description: The ego (IDM) follows a lead through background traffic.
    ego: {lane: 1, speed_kmh: 90, driver: idm}
    actors: [{id: lead, lane: 1, headway_s: 2.0, speed_kmh: 85}]
    traffic: {count: 4, x_range_m: [-40, 150]}
    sample:
      n: 50
      seed: 60504
      ranges:
        ego.speed_kmh: [60, 110]
        actors[0].speed_kmh: [50, 100]
        actors[0].headway_s: [1.0, 3.0]
        traffic.count: [0, 6]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: pass-slower
    family: false-alarm
    description: Look-alike of CCRm — a slower vehicle in the neighbouring lane, closed on and passed safely.
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 40}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 45
      seed: 60508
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
