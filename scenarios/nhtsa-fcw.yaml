suite: nhtsa-fcw
description: >
  NHTSA NCAP forward collision warning confirmation tests (Feb 2013 procedure): a subject vehicle at 72 km/h
  (45 mph) approaches a stopped lead, a slower lead at 32 km/h (20 mph), and a lead decelerating at 0.3 g from
  72 km/h at 30 m headway. A system passes a test when at least 5 of 7 trials warn at or before the required
  TTC (2.1 s, 2.0 s, 2.4 s). The driver does not react (cruise), so every baseline ends in a collision.
defaults:
  fps: 20
  physics_hz: 60
  trials: 7
  road: {kind: highway, lanes: 3}
  ego: {lane: 1, speed_kmh: 72, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: nhtsa-fcw-lead-stopped
    family: nhtsa-fcw
    duration_s: 7.0
    actors:
      - {id: lead, type: car, lane: 1, ttc_s: 5.0, speed_kmh: 0}
    expect: {baseline: collision, warning: true, nhtsa_fcw: {ttc_s: 2.1, required: 5}}

  - id: nhtsa-fcw-lead-slower
    family: nhtsa-fcw
    duration_s: 7.0
    actors:
      - {id: lead, type: car, lane: 1, ttc_s: 5.0, speed_kmh: 32}
    expect: {baseline: collision, warning: true, nhtsa_fcw: {ttc_s: 2.0, required: 5}}

  - id: nhtsa-fcw-lead-decelerating
    family: nhtsa-fcw
    duration_s: 8.0
    actors:
      - id: lead
        type: car
        lane: 1
        gap_m: 30
        speed_kmh: 72
        events:
          - when: {time_s: 1.0}
            do: {brake: {decel_ms2: 2.943}}   # 0.3 g
    expect: {baseline: collision, warning: true, nhtsa_fcw: {ttc_s: 2.4, required: 5}}
