# Fresh draws of scenarios/train/ccr.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 5 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: Car-to-Car Rear, stationary and moving targets, with safe look-alikes.
# Much wider than the regression suites (speeds 15-110 km/h, any overlap, every look). Outcomes are whatever the
# baseline rollout gives: `testbed dataset generate` labels a clip by the simulated collision, not by `expect`.
suite: policy-train-ccr
description: Randomised CCRs / CCRm rollouts and their safe look-alikes, for clip generation (not a regression suite).
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 50, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: ccrs
    family: ccrs
    description: Ego (no ACC) drives into a stationary vehicle or obstacle in its lane.
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 0}]
    sample:
      n: 130
      seed: 60101
      ranges:
        ego.speed_kmh: [15, 100]
        actors[0].ttc_s: [5.0, 8.5]
        actors[0].lateral_m: [-0.9, 0.9]
        actors[0].type: {choice: [car, car, car, truck, motorcycle, obstacle]}
        actors[0].parked: {choice: [true, false]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        conditions.surface: {choice: [dry, dry, wet, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.height_m: [1.15, 1.6]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ccrm
    family: ccrm
    description: Ego (no ACC) closes on a slower vehicle that keeps its speed.
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 20}]
    sample:
      n: 110
      seed: 60102
      ranges:
        ego.speed_kmh: [45, 120]
        actors[0].speed_kmh: [5, 40]
        actors[0].ttc_s: [5.0, 8.5]
        actors[0].lateral_m: [-0.8, 0.8]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: queue-stop
    family: false-alarm
    description: Look-alike of CCRs — an IDM ego approaches a stopped vehicle and stops behind it in time.
    ego: {lane: 1, speed_kmh: 50, driver: idm}
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: safe}
    sample:
      n: 70
      seed: 60103
      ranges:
        ego.speed_kmh: [15, 70]
        actors[0].ttc_s: [5.0, 8.0]
        actors[0].lateral_m: [-0.5, 0.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: follow-slow
    family: false-alarm
    description: Look-alike of CCRm — an IDM ego closes on a slower vehicle and settles behind it.
    ego: {lane: 1, speed_kmh: 80, driver: idm}
    actors: [{id: target, lane: 1, ttc_s: 6, speed_kmh: 40}]
    expect: {baseline: safe}
    sample:
      n: 60
      seed: 60104
      ranges:
        ego.speed_kmh: [50, 110]
        actors[0].speed_kmh: [20, 45]
        actors[0].ttc_s: [5.0, 9.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: adjacent-stopped
    family: false-alarm
    description: Look-alike of CCRs — a stationary vehicle in the neighbouring lane or on the shoulder, passed safely.
    actors: [{id: target, lane: 2, ttc_s: 6, speed_kmh: 0}]
    expect: {baseline: safe}
    sample:
      n: 70
      seed: 60105
      ranges:
        ego.speed_kmh: [20, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [4.0, 7.0]
        actors[0].lateral_m: [-0.6, 0.6]
        actors[0].type: {choice: [car, car, truck, obstacle]}
        actors[0].parked: {choice: [true, false]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
