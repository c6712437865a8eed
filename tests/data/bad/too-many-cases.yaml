name: bad-dep
model: {alpha: 1.4, epsilon: 0.03}
thrust:
  arcs:
    - {angle_deg: 0, revs: 0.3}
    - {coast: true, revs: 0.2}
departure: {body: earth, date: 2030-07-01, vinf_kms: 2.0}
target: {body: mars, mode: flyby, max_days: 900}
optimize:
  objective: min_time
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_kms, vinf_angle_deg]
scan:
  departure: {start: 1901-01-01, stop: 2099-01-01, step_days: 1}
  grid: {model.epsilon: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.13, 0.14, 0.15]}
