"""Where a sweep's chunks run: in this process, on local worker processes, or on a Dask
cluster. Every executor runs whole chunks (each chunk is one `run_batch`), never one task per
run, and reports each chunk as it finishes; the table does not depend on which executor ran
it, on the number of workers or on the chunk size (rows are sorted by run index).

- `InProcess`: the chunks one after another in this process (`--workers 1`).
- `LocalProcesses`: `concurrent.futures.ProcessPoolExecutor` over N spawned processes. The
  workers ignore SIGINT: on Ctrl-C the parent cancels what has not started and terminates
  the workers it started, and the chunks already reported are kept. A worker that dies (its
  controller calls `os._exit`, a signal kills it, it runs out of memory) is `WorkerDied`
  naming the chunk it was running (each worker notes which it starts), once the chunks that
  finished are reported.
- `DaskExecutor`: a `distributed.Client` on an existing scheduler, the chunks as tasks. The
  workers need only the package installed: a chunk carries the base scenario's content. A
  chunk whose workers keep dying (Dask's `KilledWorker`) is `WorkerDied` too.
"""

from __future__ import annotations

import contextlib
import gc
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
import types
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from sim.errors import InputError, one_line
from sim.study.sweep.chunks import Chunk, run_chunk
from sim.study.sweep.plan import SweepPlan
from sim.world.plant import BATCH_THREADS_ENV

OnResult = Callable[[int, Any], None]
# How much longer than its own timeout a Dask client may take to connect before it is given up.
_CONNECT_SLACK_S = 2.0
# Chunks per parallel slot by default: enough to balance uneven runs, few enough to batch.
_CHUNKS_PER_SLOT = 4
_MAX_DEFAULT_CHUNK = 64
# How long the parent waits for a broken pool's workers to end before it reads their exit codes.
_JOIN_S = 10.0


class WorkerDied(RuntimeError):
    """A worker process ended while it ran a task (a chunk): `chunk` is its index (None when it
    cannot be told), `how` what is known of the end ("exit code 7", "killed by SIGKILL")."""

    def __init__(self, chunk: int | None, how: str) -> None:
        where = "before it started a task" if chunk is None else f"running task {chunk}"
        super().__init__(f"a worker process died ({how}) {where}")
        self.chunk, self.how = chunk, how


class Executor(Protocol):
    """Runs `fn` over tasks; `on_result(index, result)` as each one finishes."""

    slots: int  # how many chunks run at once

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Any], on_result: OnResult) -> None: ...

    def close(self) -> None: ...


class InProcess:
    """The chunks one after another, in this process."""

    slots = 1

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Any], on_result: OnResult) -> None:
        for i, task in enumerate(tasks):
            on_result(i, fn(task))

    def close(self) -> None:
        pass


# In a worker process: where it says which task it starts (`_worker_init`).
_started: Any = None


def _worker_init(threads: int, started: Any = None) -> None:
    global _started
    # A terminal's Ctrl-C reaches the whole process group: the parent alone handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The workers' batches share the cores instead of each taking all of them.
    os.environ[BATCH_THREADS_ENV] = str(threads)
    _started = started


def _tracked(fn: Callable[[Any], Any], index: int, task: Any) -> Any:
    """In a worker: note this process's id against the task before running it (a shared
    array, one slot a task), so that the parent can name the task of a worker that dies."""
    if _started is not None:
        _started[index] = os.getpid()
    return fn(task)


def _how_it_ended(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _dead_worker(
    procs: Sequence[multiprocessing.process.BaseProcess], started: Any, finished: set[int]
) -> WorkerDied:
    """Which worker died, and the task it was running. Once one dies the pool terminates the
    others (SIGTERM): the one that died ended otherwise. Its task is the one it noted
    (`_tracked`) that did not finish: a worker runs one task at a time."""
    for proc in procs:
        proc.join(_JOIN_S)
    running = {pid: i for i, pid in enumerate(started[:]) if pid and i not in finished}
    dead = [p for p in procs if p.exitcode not in (None, -signal.SIGTERM)]
    if not dead:  # it ended by SIGTERM itself: a process that left a task unfinished
        dead = [p for p in procs if p.pid in running]
    if not dead:
        return WorkerDied(None, "its end unknown")
    proc = dead[0]
    how = "its end unknown" if proc.exitcode is None else _how_it_ended(proc.exitcode)
    return WorkerDied(running.get(proc.pid), how)


@contextlib.contextmanager
def _workers_skip_the_main_module() -> Iterator[None]:
    """Worker processes are spawned, and spawn runs the parent's main module again in each
    worker (to find what the tasks name there): a plain script that calls `sim.sweep()`
    without `if __name__ == "__main__":` would sweep again in every worker. The tasks name
    only the package's own functions, so while the workers start, the parent's main module
    is a blank one that spawn has nothing to run from."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


class LocalProcesses:
    """The chunks over `workers` spawned processes of this machine; one chunk too (a resume's
    last, say), so that a worker that dies is reported and not this process's end."""

    def __init__(self, workers: int) -> None:
        self.slots = workers

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Any], on_result: OnResult) -> None:
        if not tasks:
            return
        before = set(multiprocessing.active_children())
        context = multiprocessing.get_context("spawn")
        started = context.Array("q", len(tasks))  # the pid that started each task, or 0
        pool = ProcessPoolExecutor(
            max_workers=min(self.slots, len(tasks)),
            mp_context=context,
            initializer=_worker_init,
            initargs=(max(1, (os.cpu_count() or 1) // self.slots), started),
        )
        futures = {}
        finished: set[int] = set()
        try:
            with _workers_skip_the_main_module():
                futures = {pool.submit(_tracked, fn, i, task): i for i, task in enumerate(tasks)}
            # The pool starts its workers as the tasks are submitted (spawn: one a task, up to
            # its size): they are all here now.
            procs = sorted(set(multiprocessing.active_children()) - before, key=lambda p: p.pid)
            broken = False
            for fut in as_completed(futures):
                try:
                    result = fut.result()
                except BrokenProcessPool:  # every task not done by then: the others still count
                    broken = True
                    continue
                finished.add(futures[fut])
                on_result(futures[fut], result)
            if broken:
                # The pool's own thread reaps its workers as it breaks: once it is shut down
                # each worker's end is known (a join racing that thread could find none).
                pool.shutdown(wait=True, cancel_futures=True)
                raise _dead_worker(procs, started, finished)
        except BaseException:
            for fut in futures:
                fut.cancel()
            # Stop the chunks still running: terminate the worker processes this pool started.
            for proc in set(multiprocessing.active_children()) - before:
                proc.terminate()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        pass


# A scheduler address: [scheme://]host:port (the host a name, an IPv4 or a bracketed IPv6).
_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


@dataclass(frozen=True)
class DaskTLS:
    """The client's side of a TLS connection to the scheduler (`tls://`): the certificate
    authority that signed the cluster's certificates, and this client's certificate and key
    (PEM files), as `distributed.Security` takes them."""

    ca_file: Path
    cert_file: Path
    key_file: Path | None = None

    def check(self) -> None:
        for option, path in (
            ("--dask-tls-ca", self.ca_file),
            ("--dask-tls-cert", self.cert_file),
            ("--dask-tls-key", self.key_file),
        ):
            if path is not None and not Path(path).is_file():
                raise InputError(path, option, "no such file")


def _check_address(address: str, tls: DaskTLS | None) -> None:
    m = _ADDRESS.match(address)
    if m is None:
        raise InputError(
            None,
            "--dask",
            f"{address!r} is not a scheduler address: give host:port or "
            "tcp://host:port (tls://host:port with the --dask-tls-* files)",
        )
    if not 0 < int(m.group(3)) < 65536:
        raise InputError(None, "--dask", f"{address!r}: the port must be 1..65535")
    if m.group(1) == "tls" and tls is None:
        raise InputError(
            None,
            "--dask",
            f"{address!r} is a TLS address: give the certificate authority and this "
            "client's certificate and key (--dask-tls-ca, --dask-tls-cert, --dask-tls-key)",
        )


@contextlib.contextmanager
def _quiet_client_teardown() -> Iterator[None]:
    """A Client whose connection failed closes itself when it is collected and prints what
    went wrong then; the clean error has been said already: keep that quiet."""
    previous = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        obj = getattr(unraisable, "object", None)
        if "distributed" not in getattr(obj, "__module__", "") and "Client" not in repr(obj):
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        gc.collect()
        sys.unraisablehook = previous


class DaskExecutor:
    """The chunks as tasks on an existing Dask `distributed` scheduler.

    The cluster must be one you trust: the chunks go to it and their rows come back through
    Dask's serialization (pickle), which runs whatever the other side sends. `tls` gives the
    certificates for a `tls://` scheduler."""

    def __init__(
        self, address: str, *, timeout_s: float = 10.0, tls: DaskTLS | None = None
    ) -> None:
        _check_address(address, tls)
        if tls is not None:
            tls.check()
        try:
            from distributed import Client, Security
        except ImportError:
            raise InputError(
                None, "--dask", "needs the 'distributed' package: pip install 'auvsim[cluster]'"
            ) from None
        security = None
        if tls is not None:
            security = Security(
                tls_ca_file=str(tls.ca_file),
                tls_client_cert=str(tls.cert_file),
                tls_client_key=None if tls.key_file is None else str(tls.key_file),
                require_encryption=True,
            )
        # The client is made on a thread of its own: a server at the address that is not a
        # Dask scheduler accepts the connection and never answers, and Client's own timeout
        # does not cover that wait.
        made: dict[str, Any] = {}

        def connect() -> None:
            try:
                made["client"] = Client(
                    address, timeout=timeout_s, set_as_default=False, security=security
                )
            except BaseException as exc:  # reported by the caller, on its thread
                made["error"] = exc

        with _quiet_client_teardown():
            thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
            thread.start()
            thread.join(timeout_s + _CONNECT_SLACK_S)
            error = made.pop("error", None)
            if thread.is_alive() or error is not None or "client" not in made:
                why = "no answer" if error is None else one_line(error)
                made.clear()
                raise InputError(
                    None,
                    "--dask",
                    f"no Dask scheduler answered at {address!r} within {timeout_s:g} s ({why})",
                )
        self.client = made["client"]
        self.slots = max(1, sum(self.client.nthreads().values()))

    def run(self, fn: Callable[[Any], Any], tasks: Sequence[Any], on_result: OnResult) -> None:
        from distributed import KilledWorker
        from distributed import as_completed as dask_completed

        futures = [self.client.submit(fn, task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in dask_completed(futures, loop=self.client.loop):
                try:
                    result = fut.result()
                except KilledWorker as exc:  # the scheduler gave up on it after its retries
                    raise WorkerDied(index[fut.key], f"Dask: {one_line(exc)}") from None
                on_result(index[fut.key], result)
        except BaseException:
            self.client.cancel(futures)
            raise

    def close(self) -> None:
        self.client.close()


def make_executor(
    *,
    workers: int | None = None,
    dask: str | None = None,
    dask_timeout_s: float = 10.0,
    dask_tls: DaskTLS | None = None,
) -> Executor:
    """Dask when an address is given; else `workers` local processes (default: every core),
    in this process for one."""
    if workers is not None and workers < 1:
        raise InputError(None, "--workers", f"must be at least 1, got {workers}")
    if dask is not None:
        if workers is not None:
            raise InputError(None, "--workers", "the Dask cluster has its own workers")
        if not (math.isfinite(dask_timeout_s) and dask_timeout_s > 0):
            raise InputError(None, "--dask-timeout", f"must be > 0 s, got {dask_timeout_s}")
        return DaskExecutor(dask, timeout_s=dask_timeout_s, tls=dask_tls)
    n = workers if workers is not None else (os.cpu_count() or 1)
    return InProcess() if n == 1 else LocalProcesses(n)


def default_chunk_size(runs: int, slots: int) -> int:
    """About four chunks per parallel slot, at most 64 runs each; in this process (one slot,
    the batch itself on every core) chunks of 64: there is nothing to balance, and a larger
    batch keeps the threads busier."""
    per_slot = 1 if slots == 1 else _CHUNKS_PER_SLOT
    return max(1, min(_MAX_DEFAULT_CHUNK, math.ceil(runs / (per_slot * slots))))


def check_chunk_size(chunk_size: int | None) -> None:
    """Bad input naming `--chunk-size` unless it is None (automatic) or at least 1."""
    if chunk_size is not None and chunk_size < 1:
        raise InputError(None, "--chunk-size", f"must be at least 1, got {chunk_size}")


def execute(
    plan: SweepPlan,
    executor: Executor,
    *,
    chunk_size: int | None = None,
    done: frozenset[int] = frozenset(),
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the plan's runs not in `done`, in chunks; return their rows. `on_rows(rows)` is
    called with each finished chunk's rows (to keep them), `progress(done, total)` after it."""
    check_chunk_size(chunk_size)
    todo = plan.n - len(done)
    size = chunk_size or default_chunk_size(todo, executor.slots)
    chunks: list[Chunk] = plan.chunks(size, done)
    rows: list[dict[str, Any]] = []
    finished = len(done)
    if progress is not None:
        progress(finished, plan.n)

    def take(k: int, outputs: list[dict[str, Any]]) -> None:
        nonlocal finished
        part = [plan.row(i, o) for (i, _, _), o in zip(chunks[k].runs, outputs, strict=True)]
        if on_rows is not None:
            on_rows(part)
        rows.extend(part)
        finished += len(part)
        if progress is not None:
            progress(finished, plan.n)

    try:
        executor.run(run_chunk, chunks, take)
    except WorkerDied as exc:
        raise ChunkLost(exc, chunks) from None
    return rows


class ChunkLost(RuntimeError):
    """A chunk whose worker died (`WorkerDied`), named by its runs: one line."""

    def __init__(self, died: WorkerDied, chunks: Sequence[Chunk]) -> None:
        self.died = died
        if died.chunk is None:
            what = "before it started a chunk"
            self.runs: tuple[int, ...] = ()
        else:
            self.runs = tuple(i for i, _, _ in chunks[died.chunk].runs)
            first, last, n = self.runs[0], self.runs[-1], len(self.runs)
            span = f"run {first}" if n == 1 else f"{n} runs from {first} to {last}"
            what = f"running chunk {died.chunk + 1} of {len(chunks)} ({span})"
        super().__init__(f"a worker process died ({died.how}) {what}")
