"""Headless rendering for every test (MuJoCo reads MUJOCO_GL when it is first imported); shared fixtures."""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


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
