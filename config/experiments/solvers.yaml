# Every solver and stability mode on the shipped HelloWorld and LAIR data, split protocol (issue 12 item 5).
# The data folder: PBD_DATA, else ../shared/data beside the checkout (docs/results_datasets.md uses the same).
#   pbd experiment run config/experiments/solvers.yaml && pbd experiment report config/experiments/solvers.yaml
# The training options not swept are the learning core's defaults (K chosen by cross-validation, shaping with the
# arrival calibration), as in `pbd bench`.
name: solvers
description: every solver x stability mode x objective on HelloWorld (split 4/3) and LAIR (split 4/2)
datasets:
  - kind: helloworld
    name: helloworld
    path: ${PBD_DATA:-../../../shared/data}/HelloWorld/csv
    protocol: split 4/3
  - kind: lair
    name: lair
    path: ${PBD_DATA:-../../../shared/data}/LAIR/csv
    protocol: split 4/2
grid:
  objective: [likelihood, mse]
  stability: [constraint, parametrised, lyapunov]
  solver: [slsqp, mma, ccsaq, auglag, cobyla, lbfgs, bobyqa]
exclude:   # L-BFGS and BOBYQA handle no nonlinear constraints
  - { solver: lbfgs, stability: constraint }
  - { solver: lbfgs, stability: lyapunov }
  - { solver: bobyqa, stability: constraint }
  - { solver: bobyqa, stability: lyapunov }
metrics: [test_vrmse, test_sea, test_dtw, test_reached, seconds]
aggregate: [mean, median, worst, per_motion]
run:
  threads_per_cell: 1
  cell_timeout_s: 600
