"""Headless rendering for every test, no env left open by a test (even one that fails half way); shared fixtures."""

import os

import pytest

from ttt_mc._openmp import bound_openmp_spin

os.environ.setdefault("MUJOCO_GL", "egl")

bound_openmp_spin()  # as the CLI: torch's idle threads spin briefly, then sleep

# The suite's workers (pytest -n 2) share the machine's two cores: a worker with two torch threads waits at every
# parallel op for a thread the other worker has descheduled (the training tests took 1.7x as long). One thread each,
# here and in the commands the tests start (OMP_NUM_THREADS is torch's default thread count, read when it loads).
WORKER_THREADS = 1 if os.environ.get("PYTEST_XDIST_WORKER") else None
if WORKER_THREADS:
    os.environ.setdefault("OMP_NUM_THREADS", str(WORKER_THREADS))

# the files that take a minute or more (warp's kernel builds, real runs and resumes, CLI subprocesses, compiles),
# longest first: with one file a worker (--dist loadfile), starting them first lets the two workers end together
LONGEST_FILES = (
    "test_sim_warp.py",
    "test_resume.py",
    "test_learning.py",
    "test_cli.py",
    "test_fast_path.py",
    "test_experiments_runner.py",
    "test_training.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The longest files first, the rest in their usual order (the same on every worker, as xdist requires)."""
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


class TornFile:
    """A file whose write stores half of the bytes and then fails, as a full disk would."""

    def __init__(self, handle):
        self.handle = handle

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.handle.close()

    def write(self, data: bytes) -> None:
        self.handle.write(data[: len(data) // 2])
        self.handle.flush()
        raise OSError("disk full")


@pytest.fixture
def torn_fdopen():
    """A stand-in for ``os.fdopen`` whose files fail half way through their write (patch it where needed)."""
    real_fdopen = os.fdopen
    return lambda fd, mode: TornFile(real_fdopen(fd, mode))


@pytest.fixture(autouse=True)
def worker_threads():
    """A test that sets torch's thread count (a run's ``scale.threads``) leaves the worker's behind it."""
    yield
    if WORKER_THREADS:
        import torch

        torch.set_num_threads(WORKER_THREADS)


@pytest.fixture(autouse=True)
def close_envs_left_open(monkeypatch):
    """Close every PixMCEnv the test created when it ends: render workers and GL contexts do not pile up."""
    from ttt_mc.envs.pixmc_env import PixMCEnv

    created = []
    original_init = PixMCEnv.__init__

    def tracking_init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        created.append(self)

    monkeypatch.setattr(PixMCEnv, "__init__", tracking_init)
    yield
    for env in created:
        env.close()


@pytest.fixture(scope="session")
def tiny_reach_run() -> list[str]:
    """Training overrides for a one-iteration FrankaReach run in seconds: a finished run to evaluate."""
    return [
        "task=franka_reach",
        "scale.num_envs=2",
        "scale.horizon=8",
        "scale.image_size=32",
        "scale.num_workers=1",
        "scale.threads=1",  # the suite's two workers share two cores: one thread each
        "scale.physics_threads=1",
        "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
        "scale.iterations=1",
        "ppo.epochs=1",
        "ppo.minibatches=2",
        "progress=false",
    ]


@pytest.fixture(scope="session")
def train_tiny_reach(tiny_reach_run):
    """``train_tiny_reach(folder, "method=ttt", ...)``: trains the one-iteration FrankaReach run of
    :func:`tiny_reach_run` (with more overrides) into ``folder`` and returns the folder."""
    from hydra import compose, initialize_config_dir

    from ttt_mc._paths import config_dir
    from ttt_mc.assembly.config import validate_config
    from ttt_mc.training import train

    def trained(folder, *overrides):
        with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
            train(validate_config(compose("config", overrides=[*tiny_reach_run, *overrides])), folder)
        return folder

    return trained
