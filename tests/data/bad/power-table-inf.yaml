name: bad-case
model:
  alpha: 1.4
thrust:
  angle_deg: 30
initial:
  elements: {f: 1.0, e: 0.1, omega_deg: 20}
propagate:
  revs: 2
  points: 50
spacecraft:
  mass_kg: 1000
  thrust_n: 0.3
  isp_s: 3000
  power:
    table:
      r_au: [0.8, 1.0, 2.0]
      factor: [1.4, .inf, 0.4]
