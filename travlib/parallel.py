"""Running tasks in parallel: local worker processes or a Dask cluster, one way for every stage.

Simulated runs (:mod:`travlib.sim.dataset`), plan checks (:mod:`travlib.plan`) and dense-map
tiles on a cluster (:mod:`travlib.mapping`) submit their tasks through a :class:`Runner`:

:class:`ProcessRunner`
    local processes started with ``spawn`` (never ``fork``: the parent may run OpenMP or
    numba threads a forked child could deadlock in), each set up once by an initializer;
    every worker exits within half a second of its parent's death, even a ``kill -9``
    (:func:`watch_parent`), and a worker that dies is one :class:`~travlib.errors.TravlibError`
    (:data:`BROKEN_POOL_MESSAGE`) instead of a traceback. A script that starts workers needs the
    usual ``if __name__ == "__main__":`` guard.
:class:`DaskRunner`
    a Dask distributed scheduler (an address, opened and closed here, or a ``Client``); the
    payload every task needs is scattered once to all workers, and a scheduler that does not
    answer is one :class:`~travlib.errors.TravlibError`.

Both give :class:`concurrent.futures.Future` objects from :meth:`Runner.submit`;
:func:`results` yields finished ones, turning a broken pool into the error. Nothing here
imports a stage: it sits below them all.
"""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from .errors import TravlibError

#: The one message of a worker process that died.
BROKEN_POOL_MESSAGE = ("a worker process died (a script starting workers needs an "
                       "'if __name__ == \"__main__\":' guard); what was written so far is kept, "
                       "run the same command again to resume")


def watch_parent(parent_pid: int, period_s: float = 0.5) -> threading.Thread:
    """Exit this (worker) process within ``period_s`` of its parent's death, even a ``kill -9``.

    A pool's workers otherwise outlive a killed parent, asleep on their task queue, with the
    memory of their simulator and terrains. A daemon thread checks the parent's pid.
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(period_s)
        os._exit(1)

    thread = threading.Thread(target=watch, name="travlib-parent-watch", daemon=True)
    thread.start()
    return thread


def _start_worker(parent_pid: int, initializer, initargs) -> None:
    watch_parent(parent_pid)
    if initializer is not None:
        initializer(*initargs)


class Runner:
    """What :class:`ProcessRunner` and :class:`DaskRunner` have in common (a context manager)."""

    def submit(self, fn, *args):  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ProcessRunner(Runner):
    """Tasks on ``workers`` local processes (``spawn``), each set up by ``initializer(*initargs)``."""

    def __init__(self, workers: int, initializer=None, initargs=()) -> None:
        import multiprocessing as mp

        self.pool = ProcessPoolExecutor(max_workers=max(1, int(workers)), mp_context=mp.get_context("spawn"),
                                        initializer=_start_worker,
                                        initargs=(os.getpid(), initializer, initargs))

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskRunner(Runner):
    """Tasks on a Dask distributed cluster: ``fn(payload, *args)``, the payload scattered once.

    ``scheduler`` is an address (a client is opened and closed here) or a ``distributed.Client``.
    """

    def __init__(self, scheduler, payload, timeout_s: float = 10.0) -> None:
        from distributed import Client

        self.owned = isinstance(scheduler, str)
        if self.owned:
            try:
                self.client = Client(scheduler, timeout=f"{timeout_s}s")
            except (OSError, TimeoutError, ValueError) as exc:
                first = str(exc).splitlines()[0] if str(exc) else ""
                raise TravlibError(f"no Dask scheduler answers at {scheduler!r} within {timeout_s:g} s "
                                   f"({type(exc).__name__}: {first})") from None
        else:
            self.client = scheduler
        self.executor = self.client.get_executor(pure=False)   # concurrent.futures-style futures
        self.payload = self.client.scatter([payload], broadcast=True)[0]

    @property
    def threads(self) -> int:
        """Worker threads of the cluster."""
        return sum(self.client.nthreads().values()) or 1

    def submit(self, fn, *args):
        return self.executor.submit(fn, self.payload, *args)

    def close(self) -> None:
        self.executor.shutdown(wait=True)
        self.client.cancel([self.payload])
        if self.owned:
            self.client.close()


def results(futures):
    """Yield ``(future, result)`` as the ``futures`` finish (a worker that died is the one error)."""
    pending = set(futures)
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for fut in done:
            try:
                yield fut, fut.result()
            except BrokenProcessPool:
                raise TravlibError(BROKEN_POOL_MESSAGE) from None


def result(future):
    """``future.result()``, a worker that died being the one error."""
    try:
        return future.result()
    except BrokenProcessPool:
        raise TravlibError(BROKEN_POOL_MESSAGE) from None
