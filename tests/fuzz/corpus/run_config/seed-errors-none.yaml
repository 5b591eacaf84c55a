# Run config: the runs of tools/configs/errors-GRADE.yaml without the
# navigation-error states (every backend's default), but for posegraph's
# marginal covariances on graphs of up to 20 000 nodes, as there, so that
# both report its NEES (the default stops at 3 000 nodes).
backends:
  posegraph: {covariance_max_nodes: 20000}
