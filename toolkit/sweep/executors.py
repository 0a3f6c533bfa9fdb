"""Where episodes run: a local process pool (``LocalPool``) or Ray tasks on a Ray cluster (``RayPool``).

Both take the same episodes and hand back ``EpisodeResult``s as they finish; the runner does the
bookkeeping. At most ``2 x workers`` episodes are queued at a time, so a sweep of 10,000 episodes
does not hold 10,000 pending tasks. Each worker runs one episode at a time on one CPU, with one
BLAS/OpenMP thread (Ray's default for a one-CPU task; the local pool sets the same, so the two run
the same arithmetic).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import socket
import sys
from typing import Callable, Iterable, Protocol

from ..errors import AptkError
from . import rows
from .episode import EpisodeResult, run_episode
from .spec import Episode

THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")

OnResult = Callable[[EpisodeResult], None]
CRASHES = 2  # an episode in a pool that broke this many times is an error row


class ExecutorError(AptkError):
    """The pool or the Ray cluster cannot be started or reached."""


class Executor(Protocol):
    workers: int
    where: str

    def run(self, episodes: Iterable[Episode], models: str, on_result: OnResult) -> None: ...

    def close(self) -> None: ...


def lost_result(ep: Episode, why: str) -> EpisodeResult:
    """The error row of an episode whose worker died under it (a crash, the OOM killer)."""
    row = rows.error_row(ep, RuntimeError(why))
    row.update(error_type="WorkerDied", host=socket.gethostname())
    return EpisodeResult(ep.key, row, why + "\n")


def _die_with_parent() -> None:
    """A pool worker dies with the sweep: a SIGKILLed driver must not leave episodes running."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() == 1:  # the parent is already gone
            os._exit(1)


def _init_worker() -> None:
    _die_with_parent()


class LocalPool:
    """A process pool on this machine (spawned processes: each imports the toolkit once and keeps its
    models loaded between episodes)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ExecutorError(f"--workers must be at least 1, got {workers}")
        self.workers = workers
        self.where = f"local pool, {workers} worker{'s' if workers > 1 else ''}"
        self._pool: cf.ProcessPoolExecutor | None = None

    def _start(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            # in the environment the workers start with: OpenBLAS and OpenMP size their thread pools
            # when numpy and torch are imported, which is before any initializer runs
            for k in THREAD_ENV:
                os.environ.setdefault(k, "1")
            self._pool = cf.ProcessPoolExecutor(
                self.workers, mp_context=mp.get_context("spawn"), initializer=_init_worker
            )
        return self._pool

    def run(self, episodes: Iterable[Episode], models: str, on_result: OnResult) -> None:
        """When a worker dies (a crash, the OOM killer) the pool breaks and every episode in it fails
        with it, the one that ran and those queued beside it alike: they all go back to the queue on a
        fresh pool, and an episode that was in the pool when it broke ``CRASHES`` times becomes an
        error row."""
        todo = iter(episodes)
        inflight: dict[cf.Future, Episode] = {}
        crashes: dict[str, int] = {}
        cap = 2 * self.workers
        while True:
            while len(inflight) < cap:
                ep = next(todo, None)
                if ep is None:
                    break
                inflight[self._start().submit(run_episode, ep, models)] = ep
            if not inflight:
                return
            done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
            retry: list[Episode] = []
            broken = False
            for fut in done:
                ep = inflight.pop(fut)
                try:
                    res = fut.result()
                except cf.process.BrokenProcessPool:
                    broken = True
                    crashes[ep.key] = crashes.get(ep.key, 0) + 1
                    if crashes[ep.key] < CRASHES:
                        retry.append(ep)
                        continue
                    res = lost_result(
                        ep,
                        f"a worker process died {CRASHES} times while this episode was in the pool "
                        "(a crash or the out-of-memory killer)",
                    )
                on_result(res)
            if broken:  # everything still in the broken pool goes back to the queue
                for ep in inflight.values():
                    crashes[ep.key] = crashes.get(ep.key, 0) + 1
                todo = _chain(retry + list(inflight.values()), todo)
                inflight.clear()
                if self._pool is not None:
                    self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _chain(first, rest):
    yield from first
    yield from rest


class RayPool:
    """Ray tasks, one CPU each. ``address="auto"`` starts a local Ray instance with ``workers`` CPUs (or,
    where ``RAY_ADDRESS`` is set, as inside ``ray job submit``, joins that cluster); any other address
    (``HOST:6379``, ``ray://HOST:10001``) joins that cluster, whose workers must have the same aptk and
    models installed (see docs/scale.md)."""

    def __init__(self, address: str, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError as e:  # pragma: no cover - ray is a dependency
            raise ExecutorError(f"--ray needs the ray package ({e})") from None
        self.ray = ray
        self._own = False
        try:
            if address == "auto" and os.environ.get("RAY_ADDRESS"):  # inside `ray job submit`: the job's cluster
                ray.init(log_to_driver=False, configure_logging=False)
            elif address == "auto":
                ray.init(
                    num_cpus=workers or os.cpu_count(),
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                )
                self._own = True
            else:
                ray.init(address=address, log_to_driver=False, configure_logging=False)
        except Exception as e:  # noqa: BLE001 - connection and start-up errors of any kind
            what = "start a local Ray instance" if address == "auto" else f"join the Ray cluster at {address}"
            raise ExecutorError(f"cannot {what}: {e}") from None
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        joined = os.environ.get("RAY_ADDRESS", "") if address == "auto" else address
        self.where = f"Ray {'local instance' if self._own else 'cluster ' + joined}, {self.workers} CPUs"
        self._task = ray.remote(num_cpus=1, max_retries=0)(run_episode)

    def run(self, episodes: Iterable[Episode], models: str, on_result: OnResult) -> None:
        ray = self.ray
        todo = iter(episodes)
        inflight: dict = {}
        cap = max(2 * self.workers, 2)
        while True:
            while len(inflight) < cap:
                ep = next(todo, None)
                if ep is None:
                    break
                inflight[self._task.remote(ep, models)] = ep
            if not inflight:
                return
            done, _ = ray.wait(list(inflight), num_returns=1)
            for ref in done:
                ep = inflight.pop(ref)
                try:
                    res = ray.get(ref)
                except (
                    ray.exceptions.WorkerCrashedError,
                    ray.exceptions.RayTaskError,
                    ray.exceptions.NodeDiedError,
                ) as e:
                    res = lost_result(ep, f"the Ray worker died while running this episode: {type(e).__name__}: {e}")
                on_result(res)

    def close(self) -> None:
        if self.ray.is_initialized():
            self.ray.shutdown()
