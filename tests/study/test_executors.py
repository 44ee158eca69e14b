"""Where a sweep's chunks run (sim/study/executors.py): the same table on one process, on
worker processes with any chunk size, and on a Dask cluster; a Dask address that does not
answer is bad input."""

from __future__ import annotations

import os
import signal
import socket
import time

import pytest

from sim.api import sweep, sweep_plan
from sim.cli import main
from sim.errors import InputError
from sim.study.executors import (
    InProcess,
    LocalProcesses,
    WorkerDied,
    default_chunk_size,
    execute,
    make_executor,
)
from sim.study.sweep.chunks import run_chunk


def test_a_dask_address_that_does_not_answer_is_bad_input(sweep_dir, capsys):
    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    code = main(
        [
            "sweep",
            str(sweep_dir / "mc.toml"),
            "--out",
            str(sweep_dir / "no_dask"),
            "--dask",
            f"tcp://127.0.0.1:{port}",
            "--dask-timeout",
            "1",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "--dask: no Dask scheduler answered at" in err and "within 1 s" in err
    assert time.monotonic() - t0 < 60  # a bound on a hang, not a performance assertion
    assert not (sweep_dir / "no_dask").exists()


def test_identical_tables_across_workers_chunk_sizes_and_a_dask_cluster(sweep_dir, sweep_reference):
    from distributed import LocalCluster

    _, table = sweep_reference
    pool = sweep(sweep_dir / "mc.toml", workers=2, chunk_size=1)
    assert pool.equals(table)
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        out = sweep_dir / "dask"
        dask = sweep(sweep_dir / "mc.toml", out=out, dask=cluster.scheduler_address, chunk_size=3)
    assert dask.equals(table)
    ref_bytes = (sweep_dir / "ref" / "results.parquet").read_bytes()
    assert (out / "results.parquet").read_bytes() == ref_bytes


# --- executors and chunks, without simulations ------------------------------------------------
class Canned:
    """An executor that simulates nothing: each chunk's outputs are the reference sweep's
    rows for its runs (what `run_chunk` gave them). It records the chunks it was given."""

    slots = 1

    def __init__(self, table) -> None:
        self.outputs = {
            row["run"]: {k: v for k, v in row.items() if k != "run" and not k.startswith("input.")}
            for row in table.to_pylist()
        }
        self.chunks: list[list[int]] = []

    def run(self, fn, tasks, on_result) -> None:
        assert fn is run_chunk
        for k, chunk in enumerate(tasks):
            runs = [i for i, _, _ in chunk.runs]
            self.chunks.append(runs)
            on_result(k, [self.outputs[i] for i in runs])

    def close(self) -> None:
        pass


def test_execute_cuts_the_runs_into_chunks_and_rows_come_back_in_any_order(
    sweep_dir, sweep_reference
):
    _, table = sweep_reference
    plan = sweep_plan(sweep_dir / "mc.toml")
    canned = Canned(table)
    seen: list[tuple[int, int]] = []
    kept: list[list[int]] = []
    rows = execute(
        plan,
        canned,
        chunk_size=3,
        on_rows=lambda part: kept.append([r["run"] for r in part]),
        progress=lambda d, n: seen.append((d, n)),
    )
    assert canned.chunks == [[0, 1, 2], [3]] and kept == canned.chunks
    assert seen == [(0, 4), (3, 4), (4, 4)]
    assert plan.table(rows).equals(table)
    # The runs already done are not run again; progress starts from them.
    canned, seen = Canned(table), []
    rows = execute(
        plan, canned, chunk_size=1, done=frozenset({1, 2}), progress=lambda d, n: seen.append(d)
    )
    assert canned.chunks == [[0], [3]] and seen == [2, 3, 4]
    assert [r["run"] for r in rows] == [0, 3]
    assert rows[1] == table.to_pylist()[3]
    with pytest.raises(InputError, match=r"--chunk-size: must be at least 1, got 0"):
        execute(plan, Canned(table), chunk_size=0)


@pytest.mark.parametrize(
    ("runs", "slots", "size"),
    [(100, 1, 64), (10, 1, 10), (100, 4, 7), (1000, 8, 32), (5000, 8, 64), (0, 4, 1), (3, 16, 1)],
)
def test_the_default_chunk_size(runs, slots, size):
    """About four chunks per slot, at most 64 runs; one process takes chunks of 64."""
    assert default_chunk_size(runs, slots) == size


def test_which_executor_and_the_options_it_refuses():
    assert isinstance(make_executor(workers=1), InProcess)
    local = make_executor(workers=3)
    assert isinstance(local, LocalProcesses) and local.slots == 3
    with pytest.raises(InputError, match=r"--workers: must be at least 1, got 0"):
        make_executor(workers=0)
    with pytest.raises(InputError, match=r"--workers: the Dask cluster has its own workers"):
        make_executor(workers=2, dask="tcp://127.0.0.1:8786")
    for timeout in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match=r"--dask-timeout: must be > 0 s"):
            make_executor(dask="tcp://127.0.0.1:8786", dask_timeout_s=timeout)


@pytest.mark.parametrize(
    ("address", "needle"),
    [
        ("not an address", "is not a scheduler address"),
        ("tcp://127.0.0.1:70000", "the port must be 1..65535"),
        ("tls://127.0.0.1:8786", "is a TLS address: give the certificate authority"),
    ],
)
def test_a_dask_address_that_is_not_one_is_refused_before_connecting(address, needle):
    with pytest.raises(InputError, match=needle) as info:
        make_executor(dask=address, dask_timeout_s=0.1)
    assert info.value.key == "--dask"


def test_in_process_runs_each_task_in_order():
    got = []
    InProcess().run(lambda x: x * x, [3, 1, 2], lambda i, r: got.append((i, r)))
    assert got == [(0, 9), (1, 1), (2, 4)]


# --- a worker that dies -----------------------------------------------------------------------
def _dies_on_two(task: tuple[int, str]) -> int:
    """A task for the worker processes (importable by them): task 2 ends its process."""
    index, how = task
    if index == 2:
        if how == "exit":
            os._exit(9)
        os.kill(os.getpid(), signal.SIGKILL)
    return 10 * index


@pytest.mark.parametrize(("how", "said"), [("exit", "exit code 9"), ("kill", "killed by SIGKILL")])
def test_a_worker_that_dies_is_named_with_its_task(how, said):
    """Its future fails with BrokenProcessPool, as do those of the others' tasks still
    running: the worker that died is the one the pool did not terminate, its task the last it
    said it started. One task alone runs in a worker too: it does not end this process."""
    got: list[tuple[int, int]] = []
    tasks = [(i, how) for i in range(4)]
    with pytest.raises(WorkerDied) as info:
        LocalProcesses(2).run(_dies_on_two, tasks, lambda i, r: got.append((i, r)))
    assert (info.value.chunk, info.value.how) == (2, said)
    assert str(info.value) == f"a worker process died ({said}) running task 2"
    assert all(r == 10 * i and i != 2 for i, r in got)
    with pytest.raises(WorkerDied) as alone:
        LocalProcesses(2).run(_dies_on_two, [(2, how)], lambda i, r: None)
    assert alone.value.chunk == 0
