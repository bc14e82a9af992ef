suite: cut-in
description: >
  A slower vehicle in the adjacent lane cuts into the ego's lane ahead of it. Variants: initial gap, speed of
  the cutting vehicle, side (from the left or the right lane), with and without a turn signal beforehand, and a
  truck. The ego cruises at 100 km/h in the middle lane and does not react.
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 7.0
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 100, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: cut-in-{gap_m}m-{speed_kmh}kmh-lane{lane}
    family: cut-in
    actors:
      - id: cutter
        type: car
        lane: 0
        gap_m: 30
        speed_kmh: 70
        events:
          - when: {time_s: 1.0}
            do: {change_lane: {to_lane: 1, duration_s: 2.0}}
    matrix:
      actors.cutter.gap_m: [20, 30]
      actors.cutter.speed_kmh: [60, 75]
      actors.cutter.lane: [0, 2]

  - id: cut-in-signalled-{gap_m}m
    family: cut-in
    actors:
      - id: cutter
        type: car
        lane: 2
        gap_m: 30
        speed_kmh: 70
        events:
          - when: {time_s: 0.0}
            do: {signal: {side: left, duration_s: 4.0}}
          - when: {time_s: 1.5}
            do: {change_lane: {to_lane: 1, duration_s: 2.0}}
    matrix:
      actors.cutter.gap_m: [30, 40]

  - id: cut-in-gap-triggered
    family: cut-in
    description: the cutting vehicle moves over once the ego is within 20 m of it
    actors:
      - id: cutter
        type: car
        lane: 0
        gap_m: 45
        speed_kmh: 65
        events:
          - when: {gap_m_below: 20}
            do: {change_lane: {to_lane: 1, duration_s: 1.5}}

  - id: cut-in-truck
    family: cut-in
    actors:
      - id: truck
        type: truck
        lane: 2
        gap_m: 35
        speed_kmh: 70
        events:
          - when: {time_s: 0.5}
            do: {signal: {side: left, duration_s: 5.0}}
          - when: {time_s: 1.0}
            do: {change_lane: {to_lane: 1, duration_s: 3.0}}
