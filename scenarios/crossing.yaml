suite: crossing
description: >
  Straight crossing paths at a 4-way intersection (Euro NCAP CCCscp-like): the target approaches from the left
  or the right and is placed so that both fronts reach the intersection centre at the same time
  (distance = target speed x ego arrival time). Also a target that starts from the stop line, and a left turn
  across an oncoming car (CCFtap-like). The ego drives straight and does not react.
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 8.0
  road: {kind: intersection, lane_width_m: 3.5, speed_limit_kmh: 60}
  ego: {speed_kmh: 50, distance_m: 60, driver: cruise}
  expect: {baseline: collision}
scenarios:
  # ego reaches the centre after 60 m / 13.9 m/s = 4.32 s
  - id: crossing-ego50-target30-{approach}
    family: crossing
    actors:
      - {id: target, type: car, approach: left, turn: straight, distance_m: 36, speed_kmh: 30}
    matrix:
      actors.target.approach: [left, right]

  - id: crossing-ego50-target50-{approach}
    family: crossing
    actors:
      - {id: target, type: car, approach: left, turn: straight, distance_m: 60, speed_kmh: 50}
    matrix:
      actors.target.approach: [left, right]

  # ego at 30 km/h from 40 m reaches the centre after 4.8 s
  - id: crossing-ego30-target50-{approach}
    family: crossing
    ego: {speed_kmh: 30, distance_m: 40}
    actors:
      - {id: target, type: car, approach: left, turn: straight, distance_m: 66.7, speed_kmh: 50}
    matrix:
      actors.target.approach: [left, right]

  - id: crossing-from-stop-right
    family: crossing
    ego: {speed_kmh: 40}
    actors:
      - id: target
        type: car
        approach: right
        turn: straight
        distance_m: 12
        speed_kmh: 0
        events:
          - when: {time_s: 2.5}
            do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}

  - id: left-turn-across-oncoming
    family: crossing
    ego: {speed_kmh: 30, distance_m: 30, turn: left}
    actors:
      - {id: oncoming, type: car, approach: oncoming, turn: straight, distance_m: 30, speed_kmh: 30}

  - id: crossing-target-clears
    family: crossing
    description: the target crosses about 2.5 s before the ego arrives (no conflict)
    actors:
      - {id: target, type: car, approach: right, turn: straight, distance_m: 10, speed_kmh: 25}
    expect: {baseline: safe}
