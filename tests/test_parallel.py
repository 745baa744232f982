"""travlib.parallel: local processes (spawn, set up once, a dead worker is one error) and Dask."""

from __future__ import annotations

import os

import pytest

from travlib.errors import TravlibError
from travlib.parallel import BROKEN_POOL_MESSAGE, DaskRunner, ProcessRunner, result, results

_STATE: dict = {}


def _setup(value):
    _STATE["value"] = value


def _task(x):
    return _STATE["value"] + x, os.getpid()


def _die(_):
    os._exit(3)


def _payload_task(payload, x):
    return payload * x


def test_process_runner_sets_up_each_worker_and_returns_results():
    with ProcessRunner(2, _setup, (10,)) as runner:
        futures = [runner.submit(_task, i) for i in range(6)]
        got = sorted(value for _, (value, _pid) in results(futures))
        pids = {pid for _, (_, pid) in ((f, f.result()) for f in futures)}
    assert got == [10, 11, 12, 13, 14, 15] and os.getpid() not in pids


def test_a_worker_that_dies_is_one_error():
    with ProcessRunner(1) as runner:
        fut = runner.submit(_die, 0)
        with pytest.raises(TravlibError, match="a worker process died"):
            result(fut)
    assert "guard" in BROKEN_POOL_MESSAGE


def test_dask_runner_scatters_the_payload_once():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        with DaskRunner(client, 7) as runner:
            futures = [runner.submit(_payload_task, i) for i in range(3)]
            assert sorted(v for _, v in results(futures)) == [0, 7, 14]
    with pytest.raises(TravlibError, match="no Dask scheduler answers"):
        DaskRunner("tcp://127.0.0.1:9", 1, timeout_s=0.5)
