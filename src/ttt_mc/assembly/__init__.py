"""A run assembled from its config: the builders (env, policy, loss, buffer, collector, hook) with explicit
arguments, and the one mapping of config keys onto them (``from_config``), shared by training, evaluation and the
benchmarks."""
