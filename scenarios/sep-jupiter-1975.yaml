name: sep-jupiter-1975
description: >
  Solar-electric Jupiter flyby in 1975, after the JPL study the thesis cites (ref. 45,
  "1975 Jupiter Flyby Mission Using a Solar Electric Spacecraft", JPL ASD 760-18, 1968).
  alpha = 1.4 is the thesis's own value for that SEP system (thesis section I: thrust
  ~ r^-1.4 of the solar arrays). eps = 0.05 (0.30 mm/s^2 at 1 AU) and a 6 km/s launch
  excess speed are our choices, not numbers from the study (we do not have it): a light
  SEP spacecraft on a 1970s launcher, giving 650-900 day flights like the flyby studies
  of that time. Thrust arc then coast, departures March to July 1975 every 15 days.
  Planar (ecliptic-projected). Caution: eps u^(alpha-2) grows outward (0.13 at 5 AU), so
  the analytic methods are outside their domain here: measured (astral scan, default semi3)
  3 of 9 dates optimal (05-15 to 06-14, 815-1122 days) with miss_numeric 0.011-0.015 AU (the
  second method: 4 of 9, 0.5-1.15 AU), all flagged valid = False for the local thrust ratio;
  the other dates are infeasible within the analytic domain and the bounds. Use it as a survey
  (refine for exact trajectories).
model:
  alpha: 1.4
  epsilon: 0.05
thrust:
  arcs:
    - {angle_deg: 0, revs: 0.5}
    - {coast: true, revs: 0.3}
departure:
  body: earth
  date: 1975-03-01
  vinf_kms: 6.0
  vinf_angle_deg: 0.0
target:
  body: jupiter
  mode: flyby
  max_days: 1300
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", vinf_angle_deg]
scan:
  departure: {start: 1975-03-01, stop: 1975-07-01, step_days: 15}
