# Held-out test distribution of cut-in and cut-out and their look-alikes: other sample seeds and wider ranges than
# scenarios/train/cut.yaml (closer and farther cut-ins, faster lane changes, the ego in an outer lane).
suite: test-cut
description: Held-out cut-in / cut-out rollouts and look-alikes for offline evaluation (not a regression suite).
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: cut-in
    family: cut-in
    actors:
      - id: target
        lane: 0
        ttc_s: 6
        speed_kmh: 40
        events:
          - {when: {gap_m_below: 45}, do: {signal: {side: right, duration_s: 6}}}
          - {when: {gap_m_below: 18}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    sample:
      n: 45
      seed: 9301
      ranges:
        ego.speed_kmh: [55, 130]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [4.8, 9.0]
        actors[0].speed_kmh: [15, 50]
        actors[0].type: {choice: [car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [30, 80]
        actors[0].events[1].when.gap_m_below: [4, 35]
        actors[0].events[1].do.change_lane.duration_s: [1.0, 3.5]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: cut-in-silent
    family: cut-in
    actors:
      - id: target
        lane: 2
        ttc_s: 6
        speed_kmh: 40
        events: [{when: {gap_m_below: 18}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}]
    sample:
      n: 25
      seed: 9302
      ranges:
        ego.speed_kmh: [55, 130]
        actors[0].ttc_s: [4.8, 9.0]
        actors[0].speed_kmh: [15, 50]
        actors[0].events[0].when.gap_m_below: [4, 35]
        actors[0].events[0].do.change_lane.duration_s: [1.0, 3.5]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: cut-out-slow
    family: cut-out
    ego: {lane: 1, speed_kmh: 35}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 60
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 2, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    sample:
      n: 20
      seed: 9303
      ranges:
        ego.speed_kmh: [35, 60]
        actors[0].gap_m: [10, 35]
        actors[0].events[0].when.gap_m_below: [15, 60]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [0.8, 2.5]
        actors[1].ttc_s: [5.5, 9.5]
        actors[1].type: {choice: [car, truck, obstacle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: cut-out-fast
    family: cut-out
    ego: {lane: 1, speed_kmh: 60}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 110
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 2, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    sample:
      n: 20
      seed: 9304
      ranges:
        ego.speed_kmh: [60, 110]
        actors[0].gap_m: [10, 35]
        actors[0].events[0].when.gap_m_below: [15, 60]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [0.8, 2.5]
        actors[1].ttc_s: [5.5, 9.5]
        actors[1].type: {choice: [car, truck, obstacle]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: merge-ahead-safe
    family: false-alarm
    actors:
      - id: target
        lane: 2
        gap_m: 30
        speed_kmh: 120
        events:
          - {when: {time_s: 2.0}, do: {signal: {side: left, duration_s: 5}}}
          - {when: {time_s: 3.5}, do: {change_lane: {to_lane: 1, duration_s: 2.5}}}
    expect: {baseline: safe}
    sample:
      n: 25
      seed: 9304
      ranges:
        ego.speed_kmh: [45, 110]
        actors[0].gap_m: [15, 70]
        actors[0].speed_kmh: [110, 150]
        actors[0].events[1].when.time_s: [3.0, 6.5]
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
  - id: lead-leaves
    family: false-alarm
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: lead
        lane: 1
        gap_m: 25
        speed_kmh: 80
        events: [{when: {time_s: 3.0}, do: {change_lane: {to_lane: 2, duration_s: 2.0}}}]
    expect: {baseline: safe}
    sample:
      n: 25
      seed: 9305
      ranges:
        ego.speed_kmh: [55, 120]
        actors[0].gap_m: [20, 70]
        actors[0].speed_kmh: [55, 110]
        actors[0].events[0].when.time_s: [1.0, 5.0]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog, snow]}
