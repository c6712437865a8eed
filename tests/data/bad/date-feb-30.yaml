name: bad-case
model:
  alpha: 1.4
  epsilon: 0.01
thrust:
  angle_deg: 30
propagate:
  revs: 2
  points: 50
departure: {body: earth, date: 2030-02-30}
