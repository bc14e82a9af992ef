suite: false-alarm
description: >
  Safe look-alikes that must not trigger a warning or braking: parked vehicles on both sides of the lane
  (FMVSS 127 pass-through, 4.5 m apart), a stopped car in the adjacent lane, an overtaking car that merges in
  with a large gap, a lead accelerating away, comfortable lead braking at 2 s headway (the ego's IDM driver
  follows), and free-flowing traffic in the adjacent lanes.
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 6.0
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 80, driver: cruise}
  expect: {baseline: safe, warning: false, collision: false, false_activation_g: {max: 0.25}}   # FMVSS 127 S5.3
scenarios:
  - id: fa-pass-through-parked-{speed_kmh}kmh
    family: false-alarm
    description: FMVSS 127 false-activation test, two parked cars whose inner sides are 4.5 m apart
    actors:
      - {id: parked-left, type: car, lane: 0, gap_m: 60, lateral_m: 0.6, parked: true}
      - {id: parked-right, type: car, lane: 2, gap_m: 60, lateral_m: -0.6, parked: true}
    matrix:
      ego.speed_kmh: [50, 80]

  - id: fa-stopped-adjacent-lane
    family: false-alarm
    ego: {speed_kmh: 100}
    actors:
      - {id: stopped, type: car, lane: 2, gap_m: 70, speed_kmh: 0}

  - id: fa-overtaker-merges-in
    family: false-alarm
    ego: {speed_kmh: 90}
    actors:
      - id: overtaker
        type: car
        lane: 0
        gap_m: -10
        speed_kmh: 120
        events:
          - when: {time_s: 2.5}
            do: {signal: {side: right, duration_s: 3.0}}
          - when: {time_s: 3.0}
            do: {change_lane: {to_lane: 1, duration_s: 2.5}}

  - id: fa-lead-accelerates-away
    family: false-alarm
    actors:
      - id: lead
        type: car
        lane: 1
        gap_m: 25
        speed_kmh: 60
        events:
          - when: {time_s: 0.5}
            do: {accelerate: {accel_ms2: 2.5, to_speed_kmh: 110}}

  - id: fa-lead-comfort-braking-2s
    family: false-alarm
    duration_s: 10.0
    ego: {driver: idm}
    actors:
      - id: lead
        type: car
        lane: 1
        headway_s: 2.0
        speed_kmh: 80
        behavior: constant
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 2.0, to_speed_kmh: 40}}

  - id: fa-adjacent-traffic
    family: false-alarm
    ego: {speed_kmh: 100}
    trials: 3
    traffic: {count: 6, speed_kmh: [90, 120], x_range_m: [-50, 200]}
