name: bad-opt
model: {alpha: 1.4, epsilon: 0.01}
thrust: {angle_deg: 0}
initial: {circular: true}
target: {radius: 1.524, max_days: 2500}
optimize:
  objective: min_time
  vary: [angle_deg]
  bounds: {angle_deg: [-60, 'sixty']}
scan:
  grid: {model.alpha: [0, 1.4, 2]}
