# Validation distribution of the pedestrian and bicyclist families (crossing from either side, from behind an
# obstruction, along the lane) and their safe look-alikes, run closed-loop by `make model` for model selection
# only. Its own sample seeds (77xx), disjoint from scenarios/train/, scenarios/test/, scenarios/vru.yaml and
# scenarios/demo.yaml; never used for training, never used for the held-out report. Every crash draw's baseline
# (cruising ego) collides; every look-alike's baseline ends safely.
suite: val-vru
description: Closed-loop validation — pedestrian and bicyclist rollouts and their look-alikes (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 7
  road: {kind: highway, lanes: 2, lane_width_m: 3.5, speed_limit_kmh: 90}
  ego: {lane: 1, speed_kmh: 40, driver: cruise}
  expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
scenarios:
  - id: ped-cross
    family: pedestrian
    description: A pedestrian walks or runs across the ego's path from either side.
    actors: [{id: ped, type: pedestrian, speed_kmh: 5, path: {side: near, impact_pct: 50, start_m: 4.0, accel_ms2: 1.0}}]
    sample:
      n: 6
      seed: 7701
      ranges:
        ego.speed_kmh: [20, 60]
        actors[0].size: {choice: [adult, adult, child]}
        actors[0].speed_kmh: [4, 9]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.impact_pct: [20, 80]
        actors[0].path.delay_s: [0.3, 2.0]
        actors[0].path.angle_deg: [80, 100]
        actors[0].path.start_m: [3.0, 8.0]
        actors[0].path.accel_ms2: [0.8, 2.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ped-cross-obstructed
    family: pedestrian
    description: A child or adult steps out from behind a car parked at the kerb.
    actors:
      - id: ped
        type: pedestrian
        size: child
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 3.6, accel_ms2: 1.0}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    sample:
      n: 3
      seed: 7702
      ranges:
        ego.speed_kmh: [20, 50]
        actors[0].size: {choice: [child, child, adult]}
        actors[0].speed_kmh: [4, 7]
        actors[0].path.impact_pct: [25, 75]
        actors[0].path.delay_s: [0.3, 2.0]
        actors[0].obstruction.gap_m: [0.5, 2.0]
        actors[0].obstruction.lateral_m: [0.5, 1.5]
        conditions.lighting: {choice: [day, day, dusk]}
  - id: ped-along
    family: pedestrian
    description: A pedestrian walks along the ego's lane, away from it.
    actors: [{id: ped, type: pedestrian, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 5}]
    sample:
      n: 3
      seed: 7703
      ranges:
        ego.speed_kmh: [25, 70]
        actors[0].speed_kmh: [2, 6]
        actors[0].impact_pct: [25, 75]
        actors[0].ttc_s: [4.0, 5.5]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
  - id: bike-cross
    family: cyclist
    description: A bicyclist rides across the ego's path from either side.
    actors: [{id: bike, type: cyclist, speed_kmh: 15, path: {side: near, impact_pct: 50, start_m: 8.0, accel_ms2: 1.5}}]
    sample:
      n: 5
      seed: 7704
      ranges:
        ego.speed_kmh: [20, 60]
        actors[0].speed_kmh: [10, 22]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.impact_pct: [20, 80]
        actors[0].path.delay_s: [0.3, 2.0]
        actors[0].path.angle_deg: [80, 100]
        actors[0].path.start_m: [6.0, 12.0]
        actors[0].path.accel_ms2: [1.2, 2.5]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        camera.pitch_deg: [0.5, 3.5]
  - id: bike-cross-obstructed
    family: cyclist
    description: A bicyclist rides out from behind a car parked at the kerb.
    actors:
      - id: bike
        type: cyclist
        speed_kmh: 10
        path: {side: near, impact_pct: 50, start_m: 5.0, accel_ms2: 1.5}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    sample:
      n: 2
      seed: 7705
      ranges:
        ego.speed_kmh: [20, 50]
        actors[0].speed_kmh: [8, 14]
        actors[0].path.impact_pct: [25, 75]
        actors[0].path.delay_s: [0.3, 2.0]
        actors[0].obstruction.gap_m: [0.5, 2.0]
  - id: bike-along
    family: cyclist
    description: A bicyclist rides along the ego's lane, away from it.
    actors: [{id: bike, type: cyclist, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 15}]
    sample:
      n: 3
      seed: 7706
      ranges:
        ego.speed_kmh: [30, 80]
        actors[0].speed_kmh: [8, 20]
        actors[0].impact_pct: [25, 75]
        actors[0].ttc_s: [4.0, 5.5]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
  # ------------------------------------------------------------------------------------------- look-alikes
  - id: ped-stops-at-kerb
    family: false-alarm
    description: A pedestrian sets off toward the ego's path and stops at the kerb.
    actors:
      - id: ped
        type: pedestrian
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 4.0, accel_ms2: 1.0}
        events:
          - when: {time_s: 1.5}
            do: {stop: {decel_ms2: 2.0}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7711
      ranges:
        ego.speed_kmh: [20, 55]
        actors[0].speed_kmh: [4, 7]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.start_m: [4.0, 7.0]
        actors[0].events[0].when.time_s: [0.6, 1.6]
        conditions.lighting: {choice: [day, dusk, night_lit]}
  - id: ped-crossed-early
    family: false-alarm
    description: A pedestrian crosses the ego's path well before the ego gets there.
    actors: [{id: ped, type: pedestrian, speed_kmh: 5, path: {side: far, impact_pct: 50, start_m: 3.0, lead_s: 2.5}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7712
      ranges:
        ego.speed_kmh: [20, 55]
        actors[0].speed_kmh: [4, 8]
        actors[0].path.side: {choice: [near, far]}
        actors[0].path.lead_s: [2.0, 3.2]
  - id: ped-crosses-late
    family: false-alarm
    description: A pedestrian walks toward the ego's path and crosses it after the ego has passed.
    actors: [{id: ped, type: pedestrian, speed_kmh: 4, path: {side: near, impact_pct: 50, start_m: 8.0, lead_s: -1.5}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7714
      ranges:
        ego.speed_kmh: [20, 55]
        actors[0].speed_kmh: [3, 5]
        actors[0].path.start_m: [7.5, 10.0]
        actors[0].path.lead_s: [-2.0, -1.4]
  - id: vru-adjacent-lane
    family: false-alarm
    description: A bicyclist or pedestrian travels along the adjacent lane; the ego passes it.
    actors: [{id: vru, type: cyclist, lane: 0, ttc_s: 3.0, speed_kmh: 15}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 9
      seed: 7713
      ranges:
        ego.speed_kmh: [30, 75]
        actors[0].type: {choice: [cyclist, cyclist, pedestrian]}
        actors[0].speed_kmh: [4, 20]
        actors[0].ttc_s: [2.5, 5.0]
        actors[0].lateral_m: [-0.5, 0.5]
