"""Offscreen rendering of many envs: one ``mujoco.Renderer`` per process, optionally across worker processes.

Rendering (llvmpipe on CPU) is strictly sequential per GL context, so parallelism needs processes. A
``RenderPool`` gives each worker a fixed slice of the envs; the state rows and the pixel buffer live in shared
memory, so per call only a short command crosses the pipes. Results are identical to in-process rendering
because every frame is drawn from the same state row by the same model.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import weakref
from multiprocessing import shared_memory

import mujoco
import numpy as np

from ttt_mc.envs.sim import load_render_state, render_state_width

_FAST_FLAGS_OFF = (
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
)


class FrameRenderer:
    """Draws env pictures from state rows with one camera at one square size, in this process."""

    def __init__(self, model: mujoco.MjModel, camera: str | int | mujoco.MjvCamera, size: int) -> None:
        self.model = model
        self.camera = camera
        self.data = mujoco.MjData(model)
        self.renderer = mujoco.Renderer(model, size, size)
        for flag in _FAST_FLAGS_OFF:
            self.renderer.scene.flags[flag] = False

    def render_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        """Render each state row of ``rows`` (k, width) into ``out`` (k, H, W, 3) uint8, row by row."""
        for row, frame in zip(rows, out, strict=True):
            load_render_state(self.model, self.data, row)
            self.renderer.update_scene(self.data, camera=self.camera)
            self.renderer.render(out=frame)

    def close(self) -> None:
        self.renderer.close()


class LocalRenderer:
    """The single-process variant of :class:`RenderPool` (same interface)."""

    def __init__(self, model: mujoco.MjModel, camera: str, size: int, num_envs: int) -> None:
        self._frames = FrameRenderer(model, camera, size)
        self.pixels = np.zeros((num_envs, size, size, 3), dtype=np.uint8)

    def render(self, state: np.ndarray, ids: np.ndarray) -> None:
        """Refresh ``self.pixels[ids]`` from ``state[ids]``."""
        out = np.empty((len(ids), *self.pixels.shape[1:]), dtype=np.uint8)
        self._frames.render_rows(state[ids], out)
        self.pixels[ids] = out

    def close(self) -> None:
        self._frames.close()


class RenderPool:
    """``num_workers`` processes (one core each, LP_NUM_THREADS=1) rendering fixed slices of the envs."""

    def __init__(self, model: mujoco.MjModel, camera: str, size: int, num_envs: int, num_workers: int) -> None:
        width = render_state_width(model)
        self._shm = [
            shared_memory.SharedMemory(create=True, size=max(1, n))
            for n in (num_envs * width * 8, num_envs * size * size * 3, num_envs)
        ]
        shapes = ((num_envs, width), (num_envs, size, size, 3), (num_envs,))
        self.state, self.pixels, self._mask = (
            np.ndarray(shape, dtype=dt, buffer=shm.buf)
            for shape, dt, shm in zip(shapes, (np.float64, np.uint8, np.bool_), self._shm, strict=True)
        )
        self.pixels[:] = 0
        self._slices = [s for s in np.array_split(np.arange(num_envs), num_workers) if len(s)]
        ctx = mp.get_context("spawn")
        self._conns, self._procs = [], []
        for envs in self._slices:
            parent, child = ctx.Pipe()
            proc = ctx.Process(
                target=_worker_main,
                args=(
                    model,
                    camera,
                    size,
                    [s.name for s in self._shm],
                    shapes,
                    int(envs[0]),
                    int(envs[-1]) + 1,
                    child,
                ),
                daemon=True,
            )
            proc.start()
            self._conns.append(parent)
            self._procs.append(proc)
        self._finalizer = weakref.finalize(self, _shutdown, self._conns, self._procs, self._shm)
        for conn in self._conns:
            try:
                _expect_ok(conn.recv())
            except EOFError:
                self._finalizer()
                raise RuntimeError(
                    "a render worker died while starting. Workers are spawned processes: a script that builds "
                    "an env with num_workers > 1 needs an `if __name__ == '__main__':` guard (or use num_workers=1)"
                ) from None

    def render(self, state: np.ndarray, ids: np.ndarray) -> None:
        """Refresh ``self.pixels[ids]`` from ``state[ids]`` using the workers that own those envs."""
        self.state[:] = state
        self._mask[:] = False
        self._mask[ids] = True
        busy = [c for c, envs in zip(self._conns, self._slices, strict=True) if self._mask[envs].any()]
        for conn in busy:
            conn.send("render")
        for conn in busy:
            _expect_ok(conn.recv())

    def close(self) -> None:
        """Stop the workers and free the shared memory (also runs when the pool is garbage-collected)."""
        self.state = self.pixels = self._mask = None
        self._finalizer()


def _shutdown(conns, procs, shms) -> None:
    for conn in conns:
        with contextlib.suppress(BrokenPipeError, OSError):
            conn.send(None)
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.terminate()
    for shm in shms:
        with contextlib.suppress(BufferError):  # arrays over the buffer may live on; freed with them
            shm.close()
        shm.unlink()


def _expect_ok(reply: object) -> None:
    if reply != "ok":
        raise RuntimeError(f"render worker failed: {reply}")


def _next_command(conn) -> str | None:
    """The next command, or None when the parent asked to stop or went away."""
    try:
        return conn.recv()
    except EOFError:
        return None


def _worker_main(model, camera, size, shm_names, shapes, lo, hi, conn) -> None:
    """Worker loop: on 'render', draw the masked envs of [lo, hi) into the shared pixel buffer."""
    os.environ["LP_NUM_THREADS"] = "1"  # one llvmpipe thread: one core per worker
    for signum in (signal.SIGINT, signal.SIGTERM):  # Ctrl-C / a job's SIGTERM reach the whole process group:
        signal.signal(signum, signal.SIG_IGN)  # the parent finishes its iteration, then stops the workers
    shms = [shared_memory.SharedMemory(name=n) for n in shm_names]
    try:
        state, pixels, mask = (
            np.ndarray(shape, dtype=dt, buffer=shm.buf)
            for shape, dt, shm in zip(shapes, (np.float64, np.uint8, np.bool_), shms, strict=True)
        )
        frames = FrameRenderer(model, camera, size)
        conn.send("ok")
        while _next_command(conn) is not None:
            try:
                ids = lo + np.flatnonzero(mask[lo:hi])
                out = np.empty((len(ids), size, size, 3), dtype=np.uint8)
                frames.render_rows(state[ids], out)
                pixels[ids] = out
                conn.send("ok")
            except Exception as err:  # report instead of hanging the parent
                conn.send(repr(err))
        frames.close()
    finally:
        del state, pixels, mask
        for shm in shms:
            shm.close()
