"""A run assembled from its config: the typed training config (``config``: read once, checked, with its memory
estimate in ``memory``), the run folder (``run_dir``: its files and what a resume may change), the builders (env,
policy, loss, buffer, collector) with explicit arguments, and the one mapping of config keys onto them
(``from_config``), shared by training, evaluation, the experiments and the benchmarks."""
