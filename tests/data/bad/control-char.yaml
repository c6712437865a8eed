name: badcase
model:
  alpha: 1.4
  epsilon: 0.01
thrust:
  angle_deg: 30
initial:
  elements: {f: 1.0, e: 0.1, omega_deg: 20}
propagate:
  revs: 2
  points: 50
