name: bad-case
model:
  alpha: 1.4
  epsilon: 0.01
thrust:
  angle_deg: 30
initial:
  circular: false
propagate:
  revs: 2
  points: 50
