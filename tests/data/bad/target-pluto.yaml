name: bad-dep
model: {alpha: 1.4, epsilon: 0.03}
thrust:
  arcs:
    - {angle_deg: 0, revs: 0.3}
    - {coast: true, revs: 0.2}
departure: {body: earth, date: 2030-07-01, vinf_kms: 2.0}
target: {body: pluto, mode: flyby, max_days: 900}
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_kms, vinf_angle_deg]
scan:
  departure: {start: 2030-07-01, stop: 2030-08-01, step_days: 10}
