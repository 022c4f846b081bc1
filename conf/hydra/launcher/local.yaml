# Runs of a grid in parallel on this machine (hydra-joblib-launcher): as many at once as the cores hold, given
# each run's torch threads and render workers; override with hydra.launcher.n_jobs=N.
defaults:
  - joblib

n_jobs: ${ttt_mc.parallel_runs:${scale.threads},${scale.num_workers}}
