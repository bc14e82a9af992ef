# Validation distribution of cut-in (a slower neighbour moves into the ego's lane close ahead, signalling or not)
# and cut-out (the lead swerves away and reveals a stationary vehicle), with their safe look-alikes; run
# closed-loop by `make model` for model selection only. Its own sample seeds (73xx), disjoint from
# scenarios/train/, scenarios/test/ and scenarios/demo.yaml. Every crash draw's baseline (ego without ACC)
# collides; every look-alike's baseline ends safely.
suite: val-cut
description: Closed-loop validation — cut-in / cut-out rollouts and lane-change look-alikes (model selection only).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 90, x_m: 100}
scenarios:
  - id: cut-in-signal
    family: cut-in
    description: A slower neighbour signals, then cuts in close ahead of the ego (placed ttc_s ahead; the lane
      change starts when the ego is gap_m_below behind it).
    actors:
      - id: target
        lane: 0
        ttc_s: 6
        speed_kmh: 40
        events:
          - {when: {gap_m_below: 50}, do: {signal: {side: right, duration_s: 6}}}
          - {when: {gap_m_below: 20}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 4
      seed: 7301
      ranges:
        ego.speed_kmh: [70, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [5.0, 7.5]
        actors[0].speed_kmh: [25, 50]
        actors[0].type: {choice: [car, car, truck, motorcycle]}
        actors[0].events[0].when.gap_m_below: [40, 65]
        actors[0].events[1].when.gap_m_below: [20, 32]
        actors[0].events[1].do.change_lane.duration_s: [1.2, 2.2]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-in-silent
    family: cut-in
    description: A slower neighbour cuts in close ahead of the ego without signalling.
    actors:
      - id: target
        lane: 2
        ttc_s: 6
        speed_kmh: 40
        events: [{when: {gap_m_below: 20}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}]
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 3
      seed: 7302
      ranges:
        ego.speed_kmh: [70, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].ttc_s: [5.0, 7.5]
        actors[0].speed_kmh: [25, 50]
        actors[0].type: {choice: [car, car, truck]}
        actors[0].events[0].when.gap_m_below: [20, 32]
        actors[0].events[0].do.change_lane.duration_s: [1.2, 2.2]
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  - id: cut-out
    family: cut-out
    description: The lead (at the ego's speed) swerves out at the last moment and reveals a stationary vehicle
      placed ttc_s ahead of the ego.
    ego: {lane: 1, speed_kmh: 60}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 60
        events:
          - {when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 0, duration_s: 1.5}}}
      - id: stopped
        lane: 1
        ttc_s: 7
        speed_kmh: 0
    expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
    sample:
      n: 6
      seed: 7303
      ranges:
        ego.speed_kmh|actors[0].speed_kmh: [40, 90]
        actors[0].gap_m: [12, 28]
        actors[0].lateral_m: [-0.3, 0.3]
        actors[0].events[0].when.gap_m_below: [28, 50]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        actors[0].events[0].do.change_lane.duration_s: [1.0, 1.6]
        actors[1].ttc_s: [6.0, 8.5]
        actors[1].type: {choice: [car, car, truck, obstacle]}
        conditions.lighting: {choice: [day, day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, clear, rain, fog]}
        conditions.surface: {choice: [dry, dry, wet]}
        camera.noise_std: {choice: [0, 0, 0, 3]}
  # ---------------------------------------------------------------- safe look-alikes (false-alarm)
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
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7304
      ranges:
        ego.speed_kmh: [55, 95]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [25, 55]
        actors[0].speed_kmh: [110, 135]
        actors[0].events[1].when.time_s: [3.0, 5.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: lead-leaves
    family: false-alarm
    description: Look-alike of cut-out — the lead changes lane away and the ego's lane ahead is clear.
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: lead
        lane: 1
        gap_m: 30
        speed_kmh: 80
        events: [{when: {time_s: 3.0}, do: {change_lane: {to_lane: 0, duration_s: 2.0}}}]
    expect: {baseline: safe, warning: false}
    sample:
      n: 6
      seed: 7305
      ranges:
        ego.speed_kmh: [65, 90]
        actors[0].gap_m: [30, 60]
        actors[0].speed_kmh: [80, 100]
        actors[0].events[0].when.time_s: [1.5, 4.0]
        actors[0].events[0].do.change_lane.to_lane: {choice: [0, 2]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
  - id: cut-in-far
    family: false-alarm
    description: Look-alike of cut-in — a slower neighbour signals and moves into the ego's lane far ahead; the ego
      (IDM) closes in and settles behind it.
    ego: {lane: 1, speed_kmh: 90, driver: idm}
    actors:
      - id: target
        lane: 2
        gap_m: 60
        speed_kmh: 75
        events:
          - {when: {time_s: 1.0}, do: {signal: {side: left, duration_s: 4}}}
          - {when: {time_s: 2.0}, do: {change_lane: {to_lane: 1, duration_s: 2.5}}}
    expect: {baseline: safe, warning: false}
    sample:
      n: 3
      seed: 7306
      ranges:
        ego.speed_kmh: [70, 110]
        actors[0].lane: {choice: [0, 2]}
        actors[0].gap_m: [55, 80]
        actors[0].speed_kmh: [55, 90]
        actors[0].events[1].when.time_s: [1.5, 3.5]
        actors[0].type: {choice: [car, car, truck]}
        conditions.lighting: {choice: [day, dusk, night_lit, night_unlit]}
        conditions.weather: {choice: [clear, rain, fog]}
