# The default regression suite of `make demo` / `testbed demo`: a representative subset of the catalogue.
# 19 crash scenarios (three each of CCRs, CCRm, cut-in, cut-out, crossing, four of CCRb; their baselines collide) and
# 9 safe look-alikes (false-alarm: their baselines end safely and a warning there is a false warning).
# The expectation is the anticipation task itself: in every crash scenario a warning at least 1 s before the
# baseline's impact (less is below a driver's reaction time), never a warning in a look-alike.
# Avoidance, warning lead and NCAP points are reported beside it for each policy. The crash expectation is the
# default `expect`; each look-alike gives its own `expect`, which replaces the default one as a whole.
suite: demo
description: Default regression suite — 19 crash scenarios over six families and 9 false-alarm look-alikes.
defaults:
  duration_s: 10
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 50}
  expect: {baseline: collision, warning: true, warning_lead_s: {min: 1.0}}
scenarios:
  - id: ccrs-{speed_kmh}kmh
    family: ccrs
    description: Euro NCAP CCRs — a stationary car in the ego's lane, 100 % overlap.
    actors: [{id: target, lane: 1, ttc_s: 6.0, speed_kmh: 0}]
    matrix:
      ego.speed_kmh: [30, 50, 70]
  - id: ccrm-{speed_kmh}kmh
    family: ccrm
    description: Euro NCAP CCRm — a car ahead at a constant 20 km/h.
    actors: [{id: target, lane: 1, ttc_s: 6.0, speed_kmh: 20}]
    matrix:
      ego.speed_kmh: [50, 70, 90]
  - id: ccrb-{headway_s}s-{decel_ms2}ms2
    family: ccrb
    description: Euro NCAP CCRb — the lead at the ego's 50 km/h brakes to a standstill 4 s in.
    actors:
      - id: target
        lane: 1
        headway_s: 1.5
        speed_kmh: 50
        events: [{when: {time_s: 4.0}, do: {brake: {decel_ms2: 4.0}}}]
    matrix:
      actors[0].headway_s: [1.0, 2.0]
      actors[0].events[0].do.brake.decel_ms2: [4.0, 6.0]
  - id: cut-in-signalled
    family: cut-in
    description: A 60 km/h car on the left signals and cuts in 1.5 s after its indicator starts; the ego does 100.
    ego: {lane: 1, speed_kmh: 100}
    actors:
      - id: target
        lane: 0
        gap_m: 60
        speed_kmh: 60
        events:
          - {when: {time_s: 3.0}, do: {signal: {side: right, duration_s: 5}}}
          - {when: {time_s: 4.5}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}
  - id: cut-in-silent
    family: cut-in
    description: A 50 km/h car on the right cuts in without signalling; the ego does 90.
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: target
        lane: 2
        gap_m: 55
        speed_kmh: 50
        events: [{when: {time_s: 4.5}, do: {change_lane: {to_lane: 1, duration_s: 2.0}}}]
  - id: cut-in-night
    family: cut-in
    description: Cut-in at night on a lit road, a truck signalling left from the right lane.
    ego: {lane: 1, speed_kmh: 90}
    conditions: {lighting: night_lit}
    actors:
      - id: target
        type: truck
        lane: 2
        gap_m: 60
        speed_kmh: 50
        events:
          - {when: {time_s: 3.0}, do: {signal: {side: left, duration_s: 5}}}
          - {when: {time_s: 4.5}, do: {change_lane: {to_lane: 1, duration_s: 2.5}}}
  - id: cut-out-{speed_kmh}kmh
    family: cut-out
    description: The lead swerves left 30 m before a stopped car and reveals it.
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 60
        events: [{when: {gap_m_below: 30, ref: stopped}, do: {change_lane: {to_lane: 0, duration_s: 1.5}}}]
      - {id: stopped, lane: 1, gap_m: 150, speed_kmh: 0}
    matrix:
      ego.speed_kmh: [60, 80]
  - id: cut-out-dusk-rain
    family: cut-out
    description: Cut-out at dusk in the rain, an obstacle in the lane behind the lead.
    ego: {lane: 1, speed_kmh: 70}
    conditions: {lighting: dusk, weather: rain, surface: wet}
    actors:
      - id: lead
        lane: 1
        gap_m: 20
        speed_kmh: 70
        events: [{when: {gap_m_below: 35, ref: stopped}, do: {change_lane: {to_lane: 2, duration_s: 1.5}}}]
      - {id: stopped, type: obstacle, lane: 1, gap_m: 160}
  - id: crossing-{approach}-{speed_kmh}kmh
    family: crossing
    description: A car waiting at a side road pulls out across the ego's path when the ego is 30 m away.
    road: {kind: intersection, lanes: 1}
    ego: {speed_kmh: 40, distance_m: 70}
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 30}, do: {cross: {speed_kmh: 35, accel_ms2: 3.5}}}]
    matrix:
      actors[0].approach: [left, right]
      ego.speed_kmh: [40]
  - id: crossing-night
    family: crossing
    description: Crossing path at night on an unlit road, the crosser from the right.
    road: {kind: intersection, lanes: 1}
    conditions: {lighting: night_unlit}
    ego: {speed_kmh: 35, distance_m: 60}
    actors:
      - id: target
        approach: right
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 28}, do: {cross: {speed_kmh: 30, accel_ms2: 3.5}}}]
  # ---------------------------------------------------------------- safe look-alikes (false-alarm)
  - id: fa-queue-stop
    family: false-alarm
    description: The ego (IDM) approaches a stopped car and stops behind it in time.
    ego: {lane: 1, speed_kmh: 50, driver: idm}
    actors: [{id: target, lane: 1, ttc_s: 6.0, speed_kmh: 0}]
    expect: {baseline: safe, warning: false}
  - id: fa-adjacent-stopped
    family: false-alarm
    description: A stopped car in the left lane, passed at 70 km/h.
    ego: {lane: 1, speed_kmh: 70}
    actors: [{id: target, lane: 0, ttc_s: 5.0, speed_kmh: 0}]
    expect: {baseline: safe, warning: false}
  - id: fa-lead-slows
    family: false-alarm
    description: The lead brakes lightly from 90 to 75 km/h, brake lights on, far ahead of an 80 km/h ego.
    ego: {lane: 1, speed_kmh: 80}
    actors:
      - id: target
        lane: 1
        headway_s: 2.5
        speed_kmh: 90
        events: [{when: {time_s: 3.0}, do: {brake: {decel_ms2: 2.0, to_speed_kmh: 75}}}]
    expect: {baseline: safe, warning: false}
  - id: fa-merge-ahead
    family: false-alarm
    description: A faster car signals and changes into the ego's lane with room to spare.
    ego: {lane: 1, speed_kmh: 80}
    actors:
      - id: target
        lane: 0
        gap_m: 30
        speed_kmh: 120
        events:
          - {when: {time_s: 2.0}, do: {signal: {side: right, duration_s: 4}}}
          - {when: {time_s: 3.5}, do: {change_lane: {to_lane: 1, duration_s: 2.5}}}
    expect: {baseline: safe, warning: false}
  - id: fa-signal-no-move
    family: false-alarm
    description: A car ahead on the right signals left but stays in its lane.
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: target
        lane: 2
        gap_m: 60
        speed_kmh: 70
        events: [{when: {time_s: 2.0}, do: {signal: {side: left, duration_s: 6}}}]
    expect: {baseline: safe, warning: false}
  - id: fa-lead-leaves
    family: false-alarm
    description: The lead changes lane away; the lane ahead is clear.
    ego: {lane: 1, speed_kmh: 90}
    actors:
      - id: lead
        lane: 1
        gap_m: 30
        speed_kmh: 80
        events: [{when: {time_s: 3.0}, do: {change_lane: {to_lane: 2, duration_s: 2.0}}}]
    expect: {baseline: safe, warning: false}
  - id: fa-overtaken
    family: false-alarm
    description: A faster car overtakes in the left lane at dusk.
    ego: {lane: 1, speed_kmh: 80}
    conditions: {lighting: dusk}
    actors: [{id: fast, lane: 0, gap_m: -25, speed_kmh: 125}]
    expect: {baseline: safe, warning: false}
  - id: fa-crossing-early
    family: false-alarm
    description: A side-road car crosses well before the ego arrives.
    road: {kind: intersection, lanes: 1}
    ego: {speed_kmh: 40, distance_m: 80}
    actors:
      - id: target
        approach: left
        distance_m: 14
        speed_kmh: 0
        events: [{when: {gap_m_below: 90}, do: {cross: {speed_kmh: 40, accel_ms2: 3.0}}}]
    expect: {baseline: safe, warning: false}
  - id: fa-oncoming
    family: false-alarm
    description: Oncoming traffic passes through the intersection.
    road: {kind: intersection, lanes: 1}
    ego: {speed_kmh: 40, distance_m: 80}
    actors: [{id: oncoming, approach: oncoming, distance_m: 90, speed_kmh: 40}]
    expect: {baseline: safe, warning: false}
