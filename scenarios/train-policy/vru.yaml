# Fresh draws of scenarios/train/vru.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 10 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: pedestrians and bicyclists crossing or travelling along the ego's lane, with and without
# an obstruction, and their safe look-alikes. Much wider than the regression suite scenarios/vru.yaml (any impact
# location, walking to running speeds, paths off the perpendicular, children and adults, arrivals a little early or
# late so that some only just miss, every look). Outcomes are whatever the baseline rollout gives: `testbed dataset
# generate` labels a clip by the simulated collision, not by `expect`.
# Motorcycles ahead (CMRs/CMRb) are in the car-to-car rear distribution already (train/ccr.yaml, train/ccrb.yaml).
suite: policy-train-vru
description: Randomised pedestrian and bicyclist rollouts and their safe look-alikes, for clip generation (not a regression suite).
defaults:
  duration_s: 7
  road: {kind: highway, lanes: 2, lane_width_m: 3.5, speed_limit_kmh: 90}
  ego: {lane: 1, speed_kmh: 40, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: ped-cross
    family: pedestrian
    description: A pedestrian walks or runs across the ego's path from either side, synchronised to an impact location.
    actors: [{id: ped, type: pedestrian, speed_kmh: 5, path: {side: near, impact_pct: 50, start_m: 4.0, accel_ms2: 1.0}}]
    sample:
      n: 130
      seed: 60701
      ranges:
        ego.speed_kmh: [15, 70]
        actors[0].size: {choice: [adult, adult, child]}
        actors[0].speed_kmh: [3, 11]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.impact_pct: [5, 95]
        actors[0].path.delay_s: [0.0, 2.5]
        actors[0].path.angle_deg: [70, 110]
        actors[0].path.start_m: [2.5, 10.0]
        actors[0].path.accel_ms2: [0.5, 2.5]
        actors[0].path.lead_s: [-0.25, 0.25]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog]}
        camera.pitch_deg: [0.5, 3.5]
        camera.height_m: [1.15, 1.6]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ped-cross-obstructed
    family: pedestrian
    description: A child or adult steps out from behind a vehicle parked at the kerb, synchronised to an impact location.
    actors:
      - id: ped
        type: pedestrian
        size: child
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 3.6, accel_ms2: 1.0}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    sample:
      n: 60
      seed: 60702
      ranges:
        ego.speed_kmh: [15, 60]
        actors[0].size: {choice: [child, child, adult]}
        actors[0].speed_kmh: [3, 9]
        actors[0].path.impact_pct: [10, 90]
        actors[0].path.delay_s: [0.0, 2.5]
        actors[0].path.start_m: [3.0, 6.0]
        actors[0].path.accel_ms2: [0.6, 2.0]
        actors[0].path.lead_s: [-0.2, 0.2]
        actors[0].obstruction.type: {choice: [car, car, truck]}
        actors[0].obstruction.gap_m: [0.3, 2.5]
        actors[0].obstruction.lateral_m: [0.4, 2.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ped-along
    family: pedestrian
    description: A pedestrian stands or walks along the ego's lane, away from it, at an impact location.
    actors: [{id: ped, type: pedestrian, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 5}]
    sample:
      n: 60
      seed: 60703
      ranges:
        ego.speed_kmh: [20, 80]
        actors[0].size: {choice: [adult, adult, child]}
        actors[0].speed_kmh: [0, 7]
        actors[0].impact_pct: [10, 90]
        actors[0].ttc_s: [3.5, 6.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: bike-cross
    family: cyclist
    description: A bicyclist rides across the ego's path from either side, synchronised to an impact location.
    actors: [{id: bike, type: cyclist, speed_kmh: 15, path: {side: near, impact_pct: 50, start_m: 8.0, accel_ms2: 1.5}}]
    sample:
      n: 100
      seed: 60704
      ranges:
        ego.speed_kmh: [15, 70]
        actors[0].speed_kmh: [8, 25]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.impact_pct: [5, 95]
        actors[0].path.delay_s: [0.0, 2.5]
        actors[0].path.angle_deg: [70, 110]
        actors[0].path.start_m: [5.0, 15.0]
        actors[0].path.accel_ms2: [1.0, 3.0]
        actors[0].path.lead_s: [-0.25, 0.25]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog]}
        camera.pitch_deg: [0.5, 3.5]
        camera.height_m: [1.15, 1.6]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: bike-cross-obstructed
    family: cyclist
    description: A bicyclist rides out from behind a vehicle parked at the kerb, synchronised to an impact location.
    actors:
      - id: bike
        type: cyclist
        speed_kmh: 10
        path: {side: near, impact_pct: 50, start_m: 5.0, accel_ms2: 1.5}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    sample:
      n: 40
      seed: 60705
      ranges:
        ego.speed_kmh: [15, 60]
        actors[0].speed_kmh: [6, 18]
        actors[0].path.impact_pct: [10, 90]
        actors[0].path.delay_s: [0.0, 2.5]
        actors[0].path.start_m: [4.0, 8.0]
        actors[0].path.accel_ms2: [1.0, 2.5]
        actors[0].path.lead_s: [-0.2, 0.2]
        actors[0].obstruction.gap_m: [0.3, 2.5]
        actors[0].obstruction.lateral_m: [0.4, 2.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: bike-along
    family: cyclist
    description: A bicyclist rides along the ego's lane, away from it, at an impact location.
    actors: [{id: bike, type: cyclist, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 15}]
    sample:
      n: 60
      seed: 60706
      ranges:
        ego.speed_kmh: [25, 85]
        actors[0].speed_kmh: [6, 25]
        actors[0].impact_pct: [10, 90]
        actors[0].ttc_s: [3.5, 6.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  # ------------------------------------------------------------------------------------------- look-alikes
  - id: ped-stops-at-kerb
    family: false-alarm
    description: Look-alike — a pedestrian sets off toward the ego's path and stops at the kerb.
    actors:
      - id: ped
        type: pedestrian
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 4.0, accel_ms2: 1.0}
        events:
          - when: {time_s: 1.5}
            do: {stop: {decel_ms2: 2.0}}
    expect: {baseline: safe}
    sample:
      n: 50
      seed: 60711
      ranges:
        ego.speed_kmh: [15, 60]
        actors[0].size: {choice: [adult, adult, child]}
        actors[0].speed_kmh: [3, 8]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.start_m: [3.5, 8.0]
        actors[0].path.accel_ms2: [0.6, 2.0]
        actors[0].events[0].when.time_s: [0.5, 2.0]
        actors[0].events[0].do.stop.decel_ms2: [1.5, 4.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ped-crossed-early
    family: false-alarm
    description: Look-alike — a pedestrian crosses the ego's path well before the ego gets there.
    actors: [{id: ped, type: pedestrian, speed_kmh: 5, path: {side: far, impact_pct: 50, start_m: 3.0, lead_s: 2.5}}]
    expect: {baseline: safe}
    sample:
      n: 40
      seed: 60712
      ranges:
        ego.speed_kmh: [15, 60]
        actors[0].speed_kmh: [3, 10]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.start_m: [2.5, 8.0]
        actors[0].path.lead_s: [1.6, 3.5]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ped-crosses-late
    family: false-alarm
    description: Look-alike — a pedestrian walks toward the ego's path and crosses it after the ego has passed.
    actors: [{id: ped, type: pedestrian, speed_kmh: 4, path: {side: near, impact_pct: 50, start_m: 8.0, lead_s: -1.5}}]
    expect: {baseline: safe}
    sample:
      n: 30
      seed: 60714
      ranges:
        ego.speed_kmh: [15, 60]
        actors[0].speed_kmh: [3, 6]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.start_m: [7.0, 11.0]
        actors[0].path.lead_s: [-2.2, -1.2]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: vru-adjacent-lane
    family: false-alarm
    description: Look-alike — a bicyclist or pedestrian travels along the adjacent lane; the ego passes it.
    ego: {lane: 1, speed_kmh: 50, driver: cruise}
    actors: [{id: vru, type: cyclist, lane: 0, ttc_s: 3.0, speed_kmh: 15}]
    expect: {baseline: safe}
    sample:
      n: 60
      seed: 60713
      ranges:
        ego.speed_kmh: [25, 80]
        actors[0].type: {choice: [cyclist, cyclist, pedestrian]}
        actors[0].speed_kmh: [3, 22]
        actors[0].ttc_s: [2.0, 6.0]
        actors[0].lateral_m: [-0.8, 0.8]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
