# Training's settings (footdrake.learning.model.TrainConfig), all at their defaults.
#     footdrake train --demos demos.json --config my_train.yaml --out model.json
# Keys you leave out keep their defaults (docs/configuration.md, docs/learning.md).
templates:                  # terrain templates at two scales (III.C)
  medium_size: 0.06         # patch sides [m]
  large_size: 0.12
  samples: 7                # samples per patch side
  sigma: 0.01               # similarity kernel width [m]
features:                   # the hand-designed foothold features (III.D)
  medium_size: 0.06
  large_size: 0.12
  samples: 7
  edge_threshold: 0.012     # height jump that counts as a step edge [m]
reward:                     # R(s, a) of III.A (planning/reward.py)
  progress: 40.0            # per metre of progress toward the goal
  swing_collision: 5.0
  edge_collision: 5.0
  fall: 10.0
  unreachable: 100.0
  fall_margin: 0.01
  edge_clearance: 0.02
  edge_threshold: 0.012
  swing_half_width: 0.02
  swing_obstacle_tolerance: 0.01
ranking_C: 0.05             # inverse l1 strength of the eq. 6 logistic regression
gamma: 0.9                  # discount of eq. 4 and eq. 7
alpha: 0.001                # weight of ||theta||^2 in eq. 7
beta: 0.01                  # weight of the squared Bellman residuals in eq. 7
n_suboptimal: 3             # sub-optimal instances per demonstration (the paper: three)
seed: 0                     # seed of their selection
solver: clarabel            # clarabel | osqp
