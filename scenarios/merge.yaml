suite: merge
description: >
  Merge conflicts from an on-ramp: a vehicle on the ramp's acceleration lane moves into the ego's (rightmost)
  lane just ahead of it. The ego cruises and does not react.
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 8.0
  road: {kind: merge, lanes: 2, speed_limit_kmh: 110, ramp_x_m: 200, accel_lane_m: 200}
  ego: {lane: 1, speed_kmh: 100, x_m: 80, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: merge-{gap_m}m-{speed_kmh}kmh
    family: merge
    actors:
      - id: merger
        type: car
        lane: 2
        gap_m: 50
        speed_kmh: 70
        events:
          - when: {time_s: 2.0}
            do: {signal: {side: left, duration_s: 5.0}}
          - when: {time_s: 3.0}
            do: {change_lane: {to_lane: 1, duration_s: 2.5}}
    matrix:
      actors.merger.gap_m: [50, 60]
      actors.merger.speed_kmh: [60, 70]

  - id: merge-behind-ego
    family: merge
    description: the ramp vehicle merges in behind the ego (no conflict ahead)
    actors:
      - id: merger
        type: car
        lane: 2
        gap_m: -20
        speed_kmh: 90
        events:
          - when: {time_s: 3.0}
            do: {change_lane: {to_lane: 1, duration_s: 2.5}}
    expect: {baseline: safe}
