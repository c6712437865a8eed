name: out-of-plane
description: >
  Thrust out of the ecliptic from an eccentric orbit: solar-electric (alpha = 1.4), eps = 0.01,
  e0 = 0.2, the thrust 30 degrees from transverse toward radial and 10 degrees out of the ecliptic,
  for 3 revolutions. Section VII's psi (linear in e: first, linear, second) leaves its domain
  here (e^2 > eps with |xi| > eps); semi and semi3 carry psi in their averaging for every e
  (astral compare: the max_abs_err_psi_deg column).
model:
  alpha: 1.4
  epsilon: 0.01
thrust:
  angle_deg: 30
  elevation_deg: 10
initial:
  elements: {f: 1.0, e: 0.2, omega_deg: 60}
propagate:
  revs: 3
  points: 400
