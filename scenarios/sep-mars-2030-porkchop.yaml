name: sep-mars-2030-porkchop
description: >
  Porkchop map of the 2030 solar-electric (alpha = 1.4) Mars flyby window: Earth departures
  from July to December 2030 every 30 days x fixed times of flight (target.days), the
  smallest thrust level that makes each cell (min_epsilon; epsilon free, reported as
  mm/s^2 at 1 AU by astral plot) with a 2 km/s launch in a free direction, a thrust arc
  then a coast. Every cell is a case row with its arrival date (departure + days); the
  analytic optimum is re-checked by the numeric judge and refined by numeric shooting
  with the time fixed (*_refined columns, epsilon_refined). Planar: Mars'
  ecliptic-projected position.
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
  days: 600
optimize:
  objective: min_epsilon
  vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_angle_deg]
  bounds: {vinf_angle_deg: [-90, 90]}
  refine: true
scan:
  departure: {start: 2030-07-01, stop: 2030-12-28, step_days: 30}
  grid: {target.days: [500, 600, 700, 800]}
