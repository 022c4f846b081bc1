"""MJCF builders (MjSpec): robots, the shared scene, task props."""
