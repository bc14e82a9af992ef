suite: cut-out
description: >
  The ego follows a lead vehicle at its speed; the lead swerves into the adjacent lane and reveals a stopped
  vehicle (or a debris obstacle) in the ego's lane. The ego cruises and does not react.
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 8.0
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 80, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: cut-out-stopped-car-{gap_m_below}m
    family: cut-out
    actors:
      - id: lead
        type: car
        lane: 1
        gap_m: 20
        speed_kmh: 80
        events:
          - when: {gap_m_below: 35, ref: stopped}
            do: {change_lane: {to_lane: 0, duration_s: 2.0}}
          - when: {gap_m_below: 50, ref: stopped}
            do: {signal: {side: left, duration_s: 3.0}}
      - {id: stopped, type: car, lane: 1, gap_m: 110, speed_kmh: 0}
    matrix:
      actors.lead.events[0].when.gap_m_below: [35, 50]

  - id: cut-out-stopped-truck
    family: cut-out
    ego: {speed_kmh: 100}
    actors:
      - id: lead
        type: car
        lane: 1
        gap_m: 25
        speed_kmh: 100
        events:
          - when: {gap_m_below: 45, ref: stopped}
            do: {change_lane: {to_lane: 2, duration_s: 2.0}}
      - {id: stopped, type: truck, lane: 1, gap_m: 150, speed_kmh: 0}

  - id: cut-out-obstacle
    family: cut-out
    actors:
      - id: lead
        type: car
        lane: 1
        gap_m: 20
        speed_kmh: 80
        events:
          - when: {gap_m_below: 35, ref: debris}
            do: {change_lane: {to_lane: 2, duration_s: 2.0}}
      - {id: debris, type: obstacle, lane: 1, gap_m: 110}
