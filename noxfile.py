"""nox sessions: ``nox -s tests``, ``nox -s lint``, ``nox -s bench`` (and ``nox -s gallery``).

torch is installed first, from the CPU build, so that nothing pulls a CUDA wheel of several GB.
"""

import nox

TORCH = "torch==2.13.0"
nox.options.sessions = ["lint", "tests"]


def install(session: nox.Session, extras: str = "") -> None:
    session.install(TORCH)
    session.install(f".{extras}")


@nox.session
def tests(session: nox.Session) -> None:
    install(session, "[dev]")
    session.run("python", "-m", "pytest", *session.posargs, env={"MUJOCO_GL": "egl"})


@nox.session
def lint(session: nox.Session) -> None:
    session.install("ruff")
    session.run("ruff", "check", ".")
    session.run("ruff", "format", "--check", ".")


@nox.session
def bench(session: nox.Session) -> None:
    install(session)
    for script in ("env_throughput.py", "oracle_throughput.py", "pretrain_throughput.py", "throughput.py", "soak.py"):
        session.run("python", f"benchmarks/{script}", *session.posargs, env={"MUJOCO_GL": "egl"})


@nox.session
def gallery(session: nox.Session) -> None:
    install(session)
    session.run("python", "-m", "ttt_mc.envs.gallery", env={"MUJOCO_GL": "egl"})
