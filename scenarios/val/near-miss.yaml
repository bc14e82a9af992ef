# Validation near misses: draws of the crash families whose baselines end safely but close — a side-road vehicle
# that clears the junction ahead of the ego, a neighbour that cuts in at a shorter gap than a comfortable one with
# an attentive (IDM) ego behind it, a lead that brakes hard in front of an IDM ego that brakes too, and two with a
# cruising ego where only the kinematics keep it safe: a neighbour at the ego's own speed cutting in close ahead,
# a lead that brakes and speeds up again before the ego reaches it. They are the
# look-alikes a warning that fires on every developing threat gets wrong, so `make model` chooses the operating
# point with them in the count (model selection only). Own sample seeds (76xx), disjoint from scenarios/train/,
# scenarios/test/ and scenarios/demo.yaml; every baseline claim checked with `testbed run ... --policy ttc-aeb`.
suite: val-near-miss
description: Closed-loop validation — near misses of the crash families (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10
scenarios:
  - id: crossing-clears
    family: false-alarm
    description: Near miss of crossing — the side-road vehicle pulls out early and clears the ego's path first.
    duration_s: 12
    road: {kind: intersection, lanes: 1}
    ego: {speed_kmh: 40, distance_m: 80}
    actors:
      - id: target
        approach: left
        distance_m: 15
        speed_kmh: 0
        events: [{when: {gap_m_below: 65}, do: {cross: {speed_kmh: 30, accel_ms2: 3.0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7601
      ranges:
        ego.speed_kmh: [30, 50]
        ego.distance_m: [75, 100]
        actors[0].approach: {choice: [left, right]}
        actors[0].distance_m: [14.0, 17.0]
        actors[0].events[0].when.gap_m_below: [62, 80]
        actors[0].events[0].do.cross.speed_kmh: [28, 36]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-idm
    family: false-alarm
    description: Near miss of cut-in — a slower neighbour signals and cuts in ahead; the ego (IDM) brakes and settles
      behind it.
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 90, x_m: 100, driver: idm}
    actors:
      - id: target
        lane: 0
        gap_m: 45
        speed_kmh: 70
        events:
          - {when: {time_s: 1.0}, do: {signal: {side: right, duration_s: 4}}}
          - {when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7602
      ranges:
        ego.speed_kmh: [70, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [42, 60]
        actors[0].speed_kmh: [60, 90]
        actors[0].events[1].when.time_s: [1.5, 3.0]
        actors[0].events[1].do.change_lane.duration_s: [1.5, 2.5]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: hard-brake-idm
    family: false-alarm
    description: Near miss of CCRb — the lead brakes hard; the ego (IDM) brakes with it and stops behind it.
    duration_s: 12
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 60, x_m: 100, driver: idm}
    actors:
      - id: target
        lane: 1
        headway_s: 2.0
        speed_kmh: 60
        events: [{when: {time_s: 3}, do: {brake: {decel_ms2: 4, to_speed_kmh: 0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7603
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [40, 90]
        actors[0].headway_s: [1.8, 2.8]
        actors[0].events[0].when.time_s: [2.5, 5.0]
        actors[0].events[0].do.brake.decel_ms2: [3.0, 5.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-level
    family: false-alarm
    description: Near miss of cut-in — a neighbour at the ego's own speed signals and cuts in close ahead of a
      cruising ego; the gap never closes.
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 90, x_m: 100}
    actors:
      - id: target
        lane: 0
        gap_m: 20
        speed_kmh: 90
        events:
          - {when: {time_s: 0.5}, do: {signal: {side: right, duration_s: 5}}}
          - {when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7604
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [65, 115]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [10, 35]
        actors[0].events[1].when.time_s: [1.0, 3.5]
        actors[0].events[1].do.change_lane.duration_s: [1.2, 3.0]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: ccrb-recovers
    family: false-alarm
    description: Near miss of CCRb — the lead at the ego's speed brakes in front of a cruising ego, then speeds up
      again before the ego reaches it.
    duration_s: 12
    road: {kind: highway, lanes: 3}
    ego: {lane: 1, speed_kmh: 60, x_m: 100}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 60
        events:
          - {when: {time_s: 3}, do: {brake: {decel_ms2: 3, to_speed_kmh: 30}}}
          - {when: {time_s: 4.5}, do: {accelerate: {accel_ms2: 3.0, to_speed_kmh: 130}}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 18
      seed: 7605
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [45, 100]
        actors[0].headway_s: [1.3, 2.0]
        actors[0].events[0].when.time_s: [2.0, 3.5]
        actors[0].events[0].do.brake.decel_ms2: [3.0, 6.0]
        actors[0].events[0].do.brake.to_speed_kmh: [20, 40]
        actors[0].events[1].when.time_s: [4.0, 5.0]
        actors[0].events[1].do.accelerate.accel_ms2: [2.5, 3.5]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
