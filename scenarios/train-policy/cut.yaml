# Fresh draws of scenarios/train/cut.yaml for training learned braking policies: the same families and
# ranges, every sample seed + 60000 (so 8 sample block(s) draw other parameters). The anticipation
# models train on scenarios/train/ itself, so on these episodes a policy meets their held-out behaviour, as it
# will on any suite it runs on: trained on the anticipator's own training episodes, a policy learns
# probabilities that are better separated than anywhere else (bench/RESULTS-learned-braking.md). Disjoint
# from scenarios/train/, scenarios/val/, scenarios/test/ and scenarios/demo.yaml. `make model` does not read it.
#
# The header of the original follows.
# Training distribution: cut-in (a slower neighbour moves into the ego's lane close ahead, signalling or not) and
# cut-out (the lead swerves away and reveals a stopped vehicle), with the safe look-alikes of both.
suite: policy-train-cut
description: Randomised cut-in / cut-out rollouts and lane-change look-alikes, for clip generation (not a regression suite).
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
  expect: {baseline: collision}
scenarios:
  - id: cut-in-signal
    family: cut-in
    description: A slower neighbour signals, then cuts in close ahead of the ego (placed ttc_s ahead, so the ego
      reaches it after 5-8 s; the lane change starts when the ego is gap_m_below behind it).
    actors:
      - id: target
        lane: 0
        ttc_s: 6
        speed_kmh: 40
        events:
          - {when: {gap_m_below: 45}, do: {signal: {side: right, duration_s: 6}}}
          - {when: {gap_m_below: 18}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    sample:
      n: 80
      seed: 60301
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [5.0, 8.0]
        actors[0].speed_kmh: [20, 55]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [35, 70]
        actors[0].events[1].when.gap_m_below: [6, 30]
        actors[0].events[1].do.change_lane.duration_s: [1.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-silent
    family: cut-in
    description: A slower neighbour cuts in close ahead of the ego without signalling.
    actors:
      - id: target
        lane: 0
        ttc_s: 6
        speed_kmh: 40
        events: [{when: {gap_m_below: 18}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}]
    sample:
      n: 60
      seed: 60302
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [5.0, 8.0]
        actors[0].speed_kmh: [20, 55]
        actors[0].type: {choice: [car, car, truck]}
        actors[0].events[0].when.gap_m_below: [6, 30]
        actors[0].events[0].do.change_lane.duration_s: [1.2, 3.0]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-out-slow
    family: cut-out
    description: The lead (at about the ego's speed) swerves out at the last moment and reveals a stationary vehicle
      placed ttc_s ahead of the ego.
    ego: {lane: 1, speed_kmh: 40}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 40
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 0, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    sample:
      n: 30
      seed: 60303
      ranges:
        ego.speed_kmh: [40, 55]
        actors[0].speed_kmh: [42, 57]
        actors[0].gap_m: [12, 30]
        actors[0].lateral_m: [-0.3, 0.3]
        actors[0].events[0].when.gap_m_below: [20, 50]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [1.0, 2.0]
        actors[1].ttc_s: [6.0, 9.0]
        actors[1].type: {choice: [car, car, truck, obstacle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-out-mid
    family: cut-out
    description: The lead (at about the ego's speed) swerves out at the last moment and reveals a stationary vehicle
      placed ttc_s ahead of the ego.
    ego: {lane: 1, speed_kmh: 58}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 58
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 0, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    sample:
      n: 30
      seed: 60313
      ranges:
        ego.speed_kmh: [58, 75]
        actors[0].speed_kmh: [60, 77]
        actors[0].gap_m: [12, 30]
        actors[0].lateral_m: [-0.3, 0.3]
        actors[0].events[0].when.gap_m_below: [20, 50]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [1.0, 2.0]
        actors[1].ttc_s: [6.0, 9.0]
        actors[1].type: {choice: [car, car, truck, obstacle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-out-fast
    family: cut-out
    description: The lead (at about the ego's speed) swerves out at the last moment and reveals a stationary vehicle
      placed ttc_s ahead of the ego.
    ego: {lane: 1, speed_kmh: 78}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 78
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 0, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    sample:
      n: 30
      seed: 60323
      ranges:
        ego.speed_kmh: [78, 95]
        actors[0].speed_kmh: [80, 97]
        actors[0].gap_m: [12, 30]
        actors[0].lateral_m: [-0.3, 0.3]
        actors[0].events[0].when.gap_m_below: [20, 50]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [1.0, 2.0]
        actors[1].ttc_s: [6.0, 9.0]
        actors[1].type: {choice: [car, car, truck, obstacle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog, snow]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: merge-ahead-safe
    family: false-alarm
    description: Look-alike of cut-in — a faster neighbour signals and changes into the ego's lane with room to spare.
    actors:
      - id: target
        lane: 0
        gap_m: 30
        speed_kmh: 120
        events:
          - {when: {time_s: 2.0}, do: {signal: {side: right, duration_s: 5}}}
          - {when: {time_s: 3.5}, do: {change_lane: {to_lane: 1, duration_s: 2.5}}}
    expect: {baseline: safe}
    sample:
      n: 70
      seed: 60304
      ranges:
        ego.speed_kmh: [50, 100]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [20, 60]
        actors[0].speed_kmh: [105, 140]
        actors[0].events[0].when.time_s: [1.0, 4.0]
        actors[0].events[1].when.time_s: [3.5, 6.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: signal-no-move
    family: false-alarm
    description: Look-alike of cut-in — a slower neighbour ahead signals toward the ego's lane but stays in its lane.
    actors:
      - id: target
        lane: 0
        gap_m: 60
        speed_kmh: 70
        events: [{when: {time_s: 2.0}, do: {signal: {side: right, duration_s: 6}}}]
    expect: {baseline: safe}
    sample:
      n: 50
      seed: 60305
      ranges:
        ego.speed_kmh: [60, 120]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [30, 90]
        actors[0].speed_kmh: [30, 80]
        actors[0].events[0].when.time_s: [1.0, 4.0]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: lead-leaves
    family: false-alarm
    description: Look-alike of cut-out — the lead changes lane away and the ego's lane ahead is clear.
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: lead
        lane: 1
        gap_m: 25
        speed_kmh: 80
        events: [{when: {time_s: 3.0}, do: {change_lane: {to_lane: 0, duration_s: 2.0}}}]
    expect: {baseline: safe}
    sample:
      n: 50
      seed: 60306
      ranges:
        ego.speed_kmh: [60, 110]
        actors[0].gap_m: [25, 60]
        actors[0].speed_kmh: [60, 100]
        actors[0].events[0].when.time_s: [1.5, 4.5]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
