name: sep-mars-2030-3d
description: >
  The sep-mars-2030 launch window (Earth departures July 2030 - January 2031 every 10 days,
  eps = 0.03, alpha = 1.4, thrust arc then coast, launch excess speed up to 2 km/s) against
  Mars' real, inclined position (target.planar: false): the NLP carries the out-of-plane angle
  psi (semi3's all-e averaging) with the thrust arc's elevation and the launch velocity's elevation free,
  miss_numeric is the exact 3-D re-propagation's miss from the real Mars, and refine shoots in
  3-D to < 1e-8 AU (x/y/z_end_au, *_refined columns). The thrust's elevation is measured from the
  osculating orbit's plane (thrust.frame: orbit), where the analytic model is second order.
  Measured: 19 of 19 dates optimal and valid, miss_numeric 0.0001-0.0024 AU (the ecliptic frame:
  14 valid, up to 0.024 AU) (docs/scenario.md, "Planet targets in 3-D").
model:
  alpha: 1.4
  epsilon: 0.03
thrust:
  frame: orbit
  arcs:
    - {angle_deg: 0, revs: 0.3}
    - {coast: true, revs: 0.2}
departure:
  body: earth
  date: 2030-07-01
  vinf_kms: 2.0
target:
  body: mars
  mode: flyby
  max_days: 900
  planar: false
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_kms, vinf_angle_deg]
  bounds: {vinf_kms: [0, 2], vinf_angle_deg: [-90, 90]}
  refine: true
scan:
  departure: {start: 2030-07-01, stop: 2031-01-01, step_days: 10}
