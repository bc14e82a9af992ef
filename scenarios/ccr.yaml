suite: euroncap-ccr
description: >
  Euro NCAP AEB Car-to-Car Rear scenarios: CCRs (stationary target, 10-80 km/h), CCRm (moving target at
  20 km/h, ego 30-80 km/h), CCRb (50/50 km/h, 12/40 m, 2/6 m/s2) and the 2026 CCRb (1 s headway, 4 m/s2,
  30-80 km/h), with overlaps as lateral offsets of the target (0.45 m = 75 %, 0.9 m = 50 % of the ego's
  1.8 m width), plus the 2026 robustness layer on one CCRb. Nominal ego driver: cruise (no reaction).
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 6.0
  road: {kind: highway, lanes: 3, lane_width_m: 3.75, speed_limit_kmh: 130}
  conditions: {weather: clear, lighting: day, surface: dry}
  ego: {lane: 1, speed_kmh: 50, driver: cruise}
  expect: {baseline: collision}
scenarios:
  # CCRs: stationary target placed at TTC 4 s.
  - id: ccrs-{speed_kmh}kmh-lat{lateral_m}m
    family: ccrs
    actors:
      - {id: target, type: car, lane: 1, ttc_s: 4.0, speed_kmh: 0}
    matrix:
      ego.speed_kmh: [10, 20, 30, 40, 50, 60, 70, 80]
      actors.target.lateral_m: [-0.9, -0.45, 0.0, 0.45, 0.9]

  # CCRm: target at a constant 20 km/h, placed at TTC 4 s.
  - id: ccrm-{speed_kmh}kmh-lat{lateral_m}m
    family: ccrm
    actors:
      - {id: target, type: car, lane: 1, ttc_s: 4.0, speed_kmh: 20}
    matrix:
      ego.speed_kmh: [30, 40, 50, 60, 70, 80]
      actors.target.lateral_m: [-0.9, 0.0, 0.9]

  # CCRb (2023 protocol): both at 50 km/h; the target brakes to standstill 1 s into the run.
  - id: ccrb-50kmh-{gap_m}m-{decel_ms2}ms2
    family: ccrb
    duration_s: 10.0
    actors:
      - id: target
        type: car
        lane: 1
        gap_m: 12
        speed_kmh: 50
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 6.0}}
    matrix:
      actors.target.gap_m: [12, 40]
      actors.target.events[0].do.brake.decel_ms2: [2.0, 6.0]

  # CCRb (2026 CA-FC): 1 s time headway, target brakes at 4 m/s2, 30-80 km/h.
  - id: ccrb2026-{speed_kmh}kmh-lat{lateral_m}m
    family: ccrb2026
    actors:
      - id: target
        type: car
        lane: 1
        headway_s: 1.0
        speed_kmh: 50
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 4.0}}
    matrix:
      ego.speed_kmh|actors.target.speed_kmh: [30, 40, 50, 60, 70, 80]   # the target runs at the ego's speed
      actors.target.lateral_m: [0.0, 0.45, 0.9]

  # Euro NCAP 2026 robustness layer on the 50 km/h CCRb: ego speed +-5 km/h, target decel +-2 m/s2,
  # headway +-0.5 s, path +-0.5 m, night without street lights.
  - id: ccrb2026-robust-50kmh
    family: ccrb2026
    ego: {speed_kmh: 50}
    actors:
      - id: target
        type: car
        lane: 1
        headway_s: 1.0
        speed_kmh: 50
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 4.0}}
    perturb:
      ego.speed_kmh: [-5, 5]
      actors.target.events[0].do.brake.decel_ms2: [-2, 2]
      actors.target.headway_s: [-0.5, 0.5]
      actors.target.lateral_m: [-0.5, 0.5]
      conditions.lighting: [night_unlit]
