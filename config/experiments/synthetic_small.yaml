# A small experiment on seeded synthetic shapes (no data files): every solver that fits in a few seconds with the
# stability modes it supports. `pbd experiment run config/experiments/synthetic_small.yaml` (issue 12).
name: synthetic_small
description: SLSQP and L-BFGS on three synthetic shapes, split 3/2, two seeds
datasets:
  - kind: synthetic
    shapes: [sshape, cshape, angle]
    demos: 5          # per shape
    points: 150
    noise: 0.002      # m
    seed: 3
protocol: split 3/2
preprocess:
  trim_speed: 0.01
train:
  k: 3
  max_iterations: 300
grid:
  solver: [slsqp, lbfgs]
  stability: [constraint, parametrised]
  seed: [1, 2]
exclude:
  - { solver: lbfgs, stability: constraint }   # L-BFGS handles no constraints
metrics: [test_vrmse, test_sea, test_reached, seconds]
aggregate: [mean, median, worst, per_motion]
run:
  threads_per_cell: 1   # fixed: a cell's result does not depend on where it ran
