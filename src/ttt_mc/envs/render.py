"""Offscreen rendering of many envs: one GL context per process, optionally across worker processes.

Rendering (llvmpipe on CPU) is strictly sequential per GL context, so parallelism needs processes. A
``RenderPool`` gives each worker a fixed slice of the envs; the state rows and the pixel buffer live in shared
memory, so per call only a short command crosses the pipes. Results are identical to in-process rendering
because every frame is drawn from the same state row by the same model.

The GL context is created here, explicitly (EGL on headless Linux unless ``MUJOCO_GL`` names another
platform), rather than by ``mujoco.Renderer`` from whatever ``MUJOCO_GL`` said when ``mujoco`` was first
imported: rendering works whatever the user imported first.

Faults: a worker that dies or raises stops the pool (``RenderWorkerError`` names it), the other workers are
stopped and the shared memory is freed; a worker whose parent dies exits and frees the shared memory itself.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import platform
import signal
import weakref
from multiprocessing import shared_memory
from multiprocessing.connection import Connection, wait

import mujoco
import numpy as np

from ttt_mc.envs.sim import load_render_state, render_state_width

_FAST_FLAGS_OFF = (
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
)
GL_PLATFORMS = ("egl", "osmesa", "glfw")  # tried in this order when MUJOCO_GL is not set
PARENT_CHECK_S = 1.0  # how often an idle worker checks that its parent is alive
REPLY_TIMEOUT_S = 600.0  # a worker silent for this long (yet alive) is treated as hung


class RenderWorkerError(RuntimeError):
    """A render worker died, raised or hung; the pool has been shut down."""


def _gl_context_class(name: str) -> type:
    if name == "egl":
        from mujoco.egl import GLContext
    elif name == "osmesa":
        from mujoco.osmesa import GLContext
    elif name in ("glfw", "glx"):
        from mujoco.glfw import GLContext
    elif name == "cgl":
        from mujoco.cgl import GLContext
    else:
        raise ValueError(
            f"MUJOCO_GL={name!r} is not an offscreen GL platform MuJoCo supports; use one of {GL_PLATFORMS}"
        )
    return GLContext


def create_gl_context(width: int, height: int):
    """A current offscreen GL context: MUJOCO_GL's platform if set, else the first of GL_PLATFORMS that works."""
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    default = ("cgl", "glfw") if platform.system() == "Darwin" else GL_PLATFORMS
    candidates = (requested,) if requested else default
    errors = []
    for name in candidates:
        try:
            context = _gl_context_class(name)(width, height)
            context.make_current()
            return context
        except Exception as err:  # ImportError, OSError, RuntimeError, GL errors: try the next platform
            errors.append(f"{name}: {type(err).__name__}: {err}")
    tried = "; ".join(errors)
    hint = f"MUJOCO_GL={requested!r} did not work" if requested else "MUJOCO_GL is not set and no platform worked"
    raise RuntimeError(
        f"no OpenGL platform for offscreen rendering ({hint}; tried {tried}). Install one (EGL: libegl1, OSMesa: "
        "libosmesa6) and set MUJOCO_GL=egl|osmesa|glfw, or use pixels=False / method=oracle"
    )


class FrameRenderer:
    """Draws env pictures from state rows with one camera at one square size, in this process."""

    def __init__(self, model: mujoco.MjModel, camera: str | int | mujoco.MjvCamera, size: int) -> None:
        if size > min(model.vis.global_.offwidth, model.vis.global_.offheight):
            raise ValueError(f"image size {size} exceeds the model's offscreen framebuffer")
        self.model = model
        self.size = size
        self.data = mujoco.MjData(model)
        self.camera = _as_camera(model, camera)
        self.gl = create_gl_context(size, size)
        self.scene = mujoco.MjvScene(model, maxgeom=10000)
        self.option = mujoco.MjvOption()
        for flag in _FAST_FLAGS_OFF:
            self.scene.flags[flag] = False
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.context)
        self.rect = mujoco.MjrRect(0, 0, size, size)
        self._upside_down = np.empty((size, size, 3), dtype=np.uint8)

    def render_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        """Render each state row of ``rows`` (k, width) into ``out`` (k, H, W, 3) uint8, row by row."""
        self.gl.make_current()
        for row, frame in zip(rows, out, strict=True):
            load_render_state(self.model, self.data, row)
            mujoco.mjv_updateScene(
                self.model, self.data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene
            )
            mujoco.mjr_render(self.rect, self.scene, self.context)
            mujoco.mjr_readPixels(self._upside_down, None, self.rect, self.context)
            frame[:] = self._upside_down[::-1]  # OpenGL's rows start at the bottom

    def close(self) -> None:
        if self.gl is not None:
            self.gl.make_current()
            self.context.free()
            self.gl.free()
            self.gl = None


def _as_camera(model: mujoco.MjModel, camera: str | int | mujoco.MjvCamera) -> mujoco.MjvCamera:
    """A fixed camera by name or id (or a free ``MjvCamera`` as given), as ``mujoco.Renderer`` sets it up."""
    if isinstance(camera, mujoco.MjvCamera):
        return camera
    camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) if isinstance(camera, str) else camera
    if isinstance(camera, str) and camera_id < 0 or not -1 <= camera_id < model.ncam:
        raise ValueError(f"unknown camera {camera!r}; the model has {model.ncam} cameras")
    view = mujoco.MjvCamera()
    view.fixedcamid = camera_id
    if camera_id == -1:
        view.type = mujoco.mjtCamera.mjCAMERA_FREE.value
        mujoco.mjv_defaultFreeCamera(model, view)
    else:
        view.type = mujoco.mjtCamera.mjCAMERA_FIXED.value
    return view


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
        self.state, self.pixels, self._mask = _views(self._shm, shapes)
        self.pixels[:] = 0
        self._slices = [s for s in np.array_split(np.arange(num_envs), num_workers) if len(s)]
        ctx = mp.get_context("spawn")
        self._conns, self._procs = [], []
        self._finalizer = weakref.finalize(self, _shutdown, self._conns, self._procs, self._shm)
        names = [s.name for s in self._shm]
        for envs in self._slices:
            parent, child = ctx.Pipe()
            bounds = (int(envs[0]), int(envs[-1]) + 1)
            args = (model, camera, size, names, shapes, *bounds, child, os.getpid())
            proc = ctx.Process(target=_worker_main, args=args, daemon=True, name=f"render-worker-{len(self._procs)}")
            proc.start()
            child.close()  # the worker holds its end: when it dies, this end reads EOF
            self._conns.append(parent)
            self._procs.append(proc)
        try:
            for index in range(len(self._procs)):
                self._reply(index, "while starting")
        except RenderWorkerError as err:
            if "died" not in str(err):
                raise
            raise RenderWorkerError(
                f"{err}. Workers are spawned processes: a script that builds an env with num_workers > 1 needs an "
                "`if __name__ == '__main__':` guard (or use num_workers=1)"
            ) from None

    def render(self, state: np.ndarray, ids: np.ndarray) -> None:
        """Refresh ``self.pixels[ids]`` from ``state[ids]`` using the workers that own those envs."""
        if self._finalizer.alive is False:
            raise RenderWorkerError("the render pool was shut down (closed, or a worker failed earlier)")
        self.state[:] = state
        self._mask[:] = False
        self._mask[ids] = True
        busy = [i for i, envs in enumerate(self._slices) if self._mask[envs].any()]
        for index in busy:
            try:
                self._conns[index].send("render")
            except (BrokenPipeError, ConnectionResetError, OSError):
                self._died(index, "while rendering")
        for index in busy:
            self._reply(index, "while rendering")

    def _reply(self, index: int, when: str) -> None:
        """Wait for worker ``index``'s answer; stop the pool with a message naming it if it died or failed."""
        conn, proc = self._conns[index], self._procs[index]
        ready = wait([conn, proc.sentinel], timeout=REPLY_TIMEOUT_S)
        if conn in ready:
            try:
                reply = conn.recv()
            except (EOFError, ConnectionResetError, OSError):
                reply = None
            if reply == "ok":
                return
            if reply is not None:
                self._fail(index, when, f"raised {reply}")
        if not ready:
            self._fail(index, when, f"did not answer within {REPLY_TIMEOUT_S:.0f} s")
        self._died(index, when)

    def _died(self, index: int, when: str) -> None:
        proc = self._procs[index]
        proc.join(timeout=5)
        self._fail(index, when, f"died (exit code {proc.exitcode})")

    def _fail(self, index: int, when: str, what: str) -> None:
        envs = self._slices[index]
        message = (
            f"render worker {index} (pid {self._procs[index].pid}, envs {envs[0]}..{envs[-1]}) {what} {when}; "
            "all render workers were stopped and their shared memory freed"
        )
        self.close()
        raise RenderWorkerError(message)

    @property
    def worker_pids(self) -> list[int]:
        return [proc.pid for proc in self._procs]

    @property
    def shm_names(self) -> list[str]:
        """Names of the shared-memory segments (under /dev/shm on Linux)."""
        return [shm.name for shm in self._shm]

    def close(self) -> None:
        """Stop the workers and free the shared memory (also runs when the pool is garbage-collected)."""
        self.state = self.pixels = self._mask = None
        self._finalizer()


def _views(shms: list[shared_memory.SharedMemory], shapes) -> tuple[np.ndarray, ...]:
    """The state rows (float64), pixel buffer (uint8) and env mask (bool) over the shared segments."""
    dtypes = (np.float64, np.uint8, np.bool_)
    return tuple(
        np.ndarray(shape, dtype=dt, buffer=shm.buf) for shape, dt, shm in zip(shapes, dtypes, shms, strict=True)
    )


def _shutdown(conns: list[Connection], procs: list, shms: list[shared_memory.SharedMemory]) -> None:
    for conn in conns:
        with contextlib.suppress(BrokenPipeError, OSError):
            conn.send(None)
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)
    for conn in conns:
        conn.close()
    for shm in shms:
        with contextlib.suppress(BufferError):  # arrays over the buffer may live on; freed with them
            shm.close()
        with contextlib.suppress(FileNotFoundError):  # a worker that outlived its parent may have freed it
            shm.unlink()


def _next_command(conn: Connection, parent_pid: int) -> str | None:
    """The next command, or None when the parent asked to stop, closed the pipe, or died."""
    while not conn.poll(PARENT_CHECK_S):
        if os.getppid() != parent_pid:
            return None
    try:
        return conn.recv()
    except (EOFError, ConnectionResetError, OSError):
        return None


def _worker_main(model, camera, size, shm_names, shapes, lo, hi, conn, parent_pid) -> None:
    """Worker loop: on 'render', draw the masked envs of [lo, hi) into the shared pixel buffer."""
    os.environ["LP_NUM_THREADS"] = "1"  # one llvmpipe thread: one core per worker
    for signum in (signal.SIGINT, signal.SIGTERM):  # Ctrl-C / a job's SIGTERM reach the whole process group:
        signal.signal(signum, signal.SIG_IGN)  # the parent finishes its iteration, then stops the workers
    shms = [shared_memory.SharedMemory(name=n) for n in shm_names]
    state, pixels, mask = _views(shms, shapes)
    frames = None
    try:
        frames = FrameRenderer(model, camera, size)
        conn.send("ok")
        while (command := _next_command(conn, parent_pid)) is not None:
            try:
                if command != "render":
                    raise ValueError(f"unknown render worker command {command!r}")
                ids = lo + np.flatnonzero(mask[lo:hi])
                out = np.empty((len(ids), size, size, 3), dtype=np.uint8)
                frames.render_rows(state[ids], out)
                pixels[ids] = out
                conn.send("ok")
            except Exception as err:  # report instead of hanging the parent
                conn.send(repr(err))
    except Exception as err:
        with contextlib.suppress(OSError):
            conn.send(repr(err))
    finally:
        if frames is not None:
            frames.close()
        del state, pixels, mask
        orphaned = os.getppid() != parent_pid
        for shm in shms:
            shm.close()
            if orphaned:  # nobody else is left to free the segments
                with contextlib.suppress(FileNotFoundError):
                    shm.unlink()
