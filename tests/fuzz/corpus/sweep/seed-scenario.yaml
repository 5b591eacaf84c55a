scenario: bathy-survey
dataset_seeds: [1, 2]
backends: [dr, posegraph]
seeds: [1, 2]
parameters:
  backends.posegraph.robust_kernel: [huber, cauchy]
