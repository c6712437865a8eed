name: sep-mars-2030
description: >
  Solar-electric (alpha = 1.4) Mars flyby launch window: Earth departures from July
  2030 to January 2031 every 10 days, eps = 0.03 (0.18 mm/s^2 at 1 AU), a thrust arc
  then a coast, launch excess speed up to 2 km/s in any direction within 90 deg of
  transverse. Minimum flight time to Mars' ecliptic-projected position at arrival
  (planar: inclinations are projected onto the ecliptic). The analytic optimum
  (t_days, miss ~ 1e-9) is re-checked with the numeric propagator and, with refine,
  polished into an exact trajectory by numeric shooting against the real ephemeris:
  the *_refined columns (t_days_refined, angle_deg_refined, ..., miss_numeric_refined
  ~ 1e-12 r0). miss_numeric stays the numeric miss of the analytic optimum in the row
  (0.001-0.035 AU at this eps with the default semi method, 0.04-0.24 AU with second);
  valid judges those analytic numbers, valid_refined the refined trajectory.
model:
  alpha: 1.4
  epsilon: 0.03
thrust:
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
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_kms, vinf_angle_deg]
  bounds: {vinf_kms: [0, 2], vinf_angle_deg: [-90, 90]}
  refine: true
scan:
  departure: {start: 2030-07-01, stop: 2031-01-01, step_days: 10}
