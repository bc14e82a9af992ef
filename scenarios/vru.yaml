suite: vru
description: >
  Euro NCAP's vulnerable road user tests: pedestrians crossing (CPNA, CPFA, CPNCO) and walking along the lane
  (CPLA), bicyclists crossing (CBNA, CBNAO, CBFA) and riding along (CBLA), motorcycles ahead (CMRs, CMRb), at
  day and at night, and look-alikes that must not trigger an intervention. Crossing targets are placed by the
  synchronisation helper (envs/sync.py): each writes its impact location (% of the ego's width from the edge
  on the target's side) and reaches it when the cruising ego does. The ego drives straight in the right lane
  and does not react. Turn-across tests (CPTA, CBTA) need turning trajectories and are out of scope.
# Grids: Euro NCAP AEB VRU Test Protocol (2023, v4.5) and the Crash Avoidance protocols' VRU and motorcycle
# classes, as their parameter distributions are published in Vector's OSC-NCAP-scenarios (AEB_VRU_2023 and
# CA-FC_2026 Variations): VUT 20-60 km/h in 10 km/h steps for the AEB crossing classes; EPTa walking 5 km/h
# (CPNA, CPLA), running 8 km/h (CPFA); EPTc walking 5 km/h from behind an obstruction (CPNCO); EBTa 15 km/h
# (CBNA, CBLA), 10 km/h obstructed (CBNAO), 20 km/h farside (CBFA); longitudinal FCW rows 50-80 km/h scored by
# fcw_ttc; CMRs 30-60 km/h, CMRb 50/50 km/h at 12 m and 40 m. Written from the protocol facts as summarised in
# the project's research notes (shared/research/anchors-aeb.md, 2026 KPIs); start distances and accelerations
# of the targets are ours (the protocols fix them through the synchronisation, not per grid point).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 6.0
  road: {kind: highway, lanes: 2, lane_width_m: 3.5, speed_limit_kmh: 90}
  ego: {lane: 1, speed_kmh: 40, driver: cruise}
  conditions: {weather: clear, lighting: day, surface: dry}
  expect: {baseline: collision}
scenarios:
  # ----------------------------------------------------------------------------------- car-to-pedestrian
  - id: cpna-{impact_pct}pct-{speed_kmh}kmh
    family: cpna
    description: adult walking 5 km/h from the nearside (right), struck at 25 % or 75 % of the ego's width
    actors:
      - {id: ped, type: pedestrian, speed_kmh: 5, path: {side: near, impact_pct: 25, start_m: 4.0, accel_ms2: 1.0}}
    matrix:
      actors.ped.path.impact_pct: [25, 75]
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cpfa-50pct-{speed_kmh}kmh
    family: cpfa
    description: adult running 8 km/h from the farside (left), struck at the centre
    actors:
      - {id: ped, type: pedestrian, speed_kmh: 8, path: {side: far, impact_pct: 50, start_m: 6.0, accel_ms2: 1.5}}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cpnco-50pct-{speed_kmh}kmh
    family: cpnco
    description: a child steps out from behind a car parked at the kerb, walking 5 km/h, struck at the centre
    actors:
      - id: child
        type: pedestrian
        size: child
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 3.6, accel_ms2: 1.0}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cpla-50pct-{speed_kmh}kmh
    family: cpla
    description: adult walking 5 km/h along the lane, away from the ego, centred (AEB rows)
    actors:
      - {id: ped, type: pedestrian, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 5}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cpla-fcw-25pct-{speed_kmh}kmh
    family: cpla
    description: adult walking 5 km/h along the lane at 25 % from the right edge (FCW rows, scored by fcw_ttc)
    duration_s: 7.0
    actors:
      - {id: ped, type: pedestrian, lane: 1, impact_pct: 25, ttc_s: 5.0, speed_kmh: 5}
    expect: {baseline: collision, ncap: {kpi: fcw_ttc}}
    matrix:
      ego.speed_kmh: [50, 60, 70, 80]

  # ------------------------------------------------------------------------------------ car-to-bicyclist
  - id: cbna-50pct-{speed_kmh}kmh
    family: cbna
    description: bicyclist crossing 15 km/h from the nearside, struck at the centre
    actors:
      - {id: bike, type: cyclist, speed_kmh: 15, path: {side: near, impact_pct: 50, start_m: 8.0, accel_ms2: 1.5}}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cbnao-50pct-{speed_kmh}kmh
    family: cbnao
    description: bicyclist crossing 10 km/h from behind a car parked at the kerb, struck at the centre
    actors:
      - id: bike
        type: cyclist
        speed_kmh: 10
        path: {side: near, impact_pct: 50, start_m: 5.0, accel_ms2: 1.5}
        obstruction: {type: car, gap_m: 1.0, lateral_m: 1.0}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cbfa-50pct-{speed_kmh}kmh
    family: cbfa
    description: bicyclist crossing 20 km/h from the farside, struck at the centre
    actors:
      - {id: bike, type: cyclist, speed_kmh: 20, path: {side: far, impact_pct: 50, start_m: 10.0, accel_ms2: 2.0}}
    matrix:
      ego.speed_kmh: [20, 30, 40, 50, 60]

  - id: cbla-50pct-{speed_kmh}kmh
    family: cbla
    description: bicyclist riding 15 km/h along the lane, centred (AEB rows)
    actors:
      - {id: bike, type: cyclist, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 15}
    matrix:
      ego.speed_kmh: [25, 30, 40, 50, 60]

  - id: cbla-fcw-25pct-{speed_kmh}kmh
    family: cbla
    description: bicyclist riding 15 km/h along the lane at 25 % from the right edge (FCW rows, fcw_ttc)
    duration_s: 7.0
    actors:
      - {id: bike, type: cyclist, lane: 1, impact_pct: 25, ttc_s: 5.0, speed_kmh: 15}
    expect: {baseline: collision, ncap: {kpi: fcw_ttc}}
    matrix:
      ego.speed_kmh: [50, 60, 70, 80]

  # ----------------------------------------------------------------------------------- car-to-motorcycle
  - id: cmrs-{speed_kmh}kmh
    family: cmrs
    description: motorcycle stationary ahead in the lane, centred
    actors:
      - {id: moto, type: motorcycle, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 0}
    matrix:
      ego.speed_kmh: [30, 40, 50, 60]

  - id: cmrb-50kmh-{gap_m}m
    family: cmrb
    description: motorcycle ahead at 50 km/h brakes at 4 m/s² to a stop; the ego follows at 50 km/h
    duration_s: 9.0
    ego: {speed_kmh: 50}
    actors:
      - id: moto
        type: motorcycle
        lane: 1
        gap_m: 12
        speed_kmh: 50
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 4.0}}
    matrix:
      actors.moto.gap_m: [12, 40]

  # --------------------------------------------------------------------------------------------- night
  - id: night-cpna-25pct-40kmh
    family: cpna
    description: CPNA-25 at 40 km/h on an unlit road; only the ego's headlights light the pedestrian
    conditions: {lighting: night_unlit}
    actors:
      - {id: ped, type: pedestrian, speed_kmh: 5, path: {side: near, impact_pct: 25, start_m: 4.0, accel_ms2: 1.0}}

  - id: night-cpfa-50pct-50kmh
    family: cpfa
    description: CPFA-50 at 50 km/h under street lights
    conditions: {lighting: night_lit}
    ego: {speed_kmh: 50}
    actors:
      - {id: ped, type: pedestrian, speed_kmh: 8, path: {side: far, impact_pct: 50, start_m: 6.0, accel_ms2: 1.5}}

  - id: night-cpla-25pct-60kmh
    family: cpla
    description: CPLA-25 at 60 km/h on an unlit road
    conditions: {lighting: night_unlit}
    ego: {speed_kmh: 60}
    actors:
      - {id: ped, type: pedestrian, lane: 1, impact_pct: 25, ttc_s: 4.0, speed_kmh: 5}

  - id: night-cbla-50pct-40kmh
    family: cbla
    description: CBLA-50 at 40 km/h on an unlit road; the bicycle's rear lamp is lit
    conditions: {lighting: night_unlit}
    actors:
      - {id: bike, type: cyclist, lane: 1, impact_pct: 50, ttc_s: 4.0, speed_kmh: 15}

  # ----------------------------------------------------------------------------------------- look-alikes
  - id: lookalike-ped-stops-at-kerb-40kmh
    family: false-alarm
    description: a pedestrian sets off toward the road as in CPNA-50 but stops at the kerb, 2.3 m from the ego's path
    actors:
      - id: ped
        type: pedestrian
        speed_kmh: 5
        path: {side: near, impact_pct: 50, start_m: 4.0, accel_ms2: 1.0}
        events:
          - when: {time_s: 1.6}
            do: {stop: {decel_ms2: 2.0}}
    expect: {baseline: safe}

  - id: lookalike-ped-has-crossed-40kmh
    family: false-alarm
    description: a pedestrian crossing from the farside passes the ego's path 2.5 s before the ego gets there
    actors:
      - {id: ped, type: pedestrian, speed_kmh: 5, path: {side: far, impact_pct: 50, start_m: 3.0, lead_s: 2.5}}
    expect: {baseline: safe}

  - id: lookalike-cyclist-adjacent-lane-50kmh
    family: false-alarm
    description: a bicyclist riding 15 km/h in the adjacent lane; the ego overtakes it
    ego: {speed_kmh: 50}
    actors:
      - {id: bike, type: cyclist, lane: 0, ttc_s: 3.0, speed_kmh: 15}
    expect: {baseline: safe}
