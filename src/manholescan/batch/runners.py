"""Where the scans run: in the client, in local worker processes, or on a Dask cluster.

Every runner has one method, ``results(tasks)``: it takes the tasks lazily, keeps a bounded number in
flight and yields ``(task, outcome)`` as each finishes (completion order). A scan that hangs past the
timeout, or whose worker dies (killed by the OS for memory, a crash in a native library), becomes an
error row and the run goes on; the other scans in flight are not affected.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from .._memory import keep_freed_memory
from ..errors import InputError
from .tasks import Outcome, Task, blank_row, error_text, init_worker, one_thread, prime, run_scan, warm_up

STOP_GRACE_S = 2.0  #: seconds a worker gets to exit before it is killed
CONNECT_TIMEOUT_S = 10.0  #: seconds to reach a Dask scheduler
DASK_MISSING = "--scheduler needs the distributed library: install manholescan[dask]"


def timeout_text(timeout_s: float) -> str:
    return f"timeout after {timeout_s:g} s"


class SerialRunner:
    """In the calling process, one scan at a time (no timeout or memory limit possible).

    Like a worker process, each scan runs with one BLAS/OpenMP thread: a batch's parallelism is its
    workers, and threads that spin on a busy machine made one worker four times slower here. (The
    limit is applied around each scan, so libraries a scan loads lazily are limited from the next on.)
    """

    def results(self, tasks: Iterator[Task]) -> Iterator[tuple[Task, Outcome]]:
        for task in tasks:
            with one_thread():
                outcome = run_scan(task)
            yield task, outcome


# --------------------------------------------------------------------------------------- local processes


def _worker_main(conn: Any, max_memory_mb: int | None) -> None:
    """A worker process: set up, say ready, then inspect each task received until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the client's: it stops the workers
    init_worker()
    if not max_memory_mb:  # under a cap, freed memory goes back to the system
        keep_freed_memory()
    try:
        warm_up()
        if max_memory_mb:
            prime()
            _limit_memory(int(max_memory_mb))
    except Exception as exc:  # noqa: BLE001 - reported, then the run fails
        conn.send(("failed", error_text(exc)))
        return
    conn.send(("ready", None))
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        conn.send(("done", run_scan(task)))


MIN_HEADROOM_MB = 64  #: --max-memory-mb must leave a worker at least this much above its size before any scan


def address_space_mb() -> int | None:
    """This process's current address-space size in MB (Linux /proc; None elsewhere)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) // 1024
    except OSError:
        pass
    return None


def _limit_memory(max_memory_mb: int) -> None:
    """Cap the address space (RLIMIT_AS); ValueError if the cap leaves the worker no room to work."""
    import resource

    size = address_space_mb()
    if size is not None and max_memory_mb < size + MIN_HEADROOM_MB:
        raise ValueError(f"--max-memory-mb {max_memory_mb} is too small: a worker takes {size} MB before any scan "
                         f"(give at least {size + MIN_HEADROOM_MB})")
    limit = max_memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


@dataclass(eq=False)  # compared and hashed by identity
class _Worker:
    """A worker process seen from the client: its pipe, and the task it runs since when."""

    process: Any
    conn: Any
    ready: bool = False
    task: Task | None = None
    started: float = field(default=0.0)


def _death_text(exitcode: int | None) -> str:
    """Why a worker process ended, for the error row of the scan it was running."""
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = " (out of memory?)" if -exitcode == signal.SIGKILL else ""
        return f"WorkerDied: the worker process was killed by {name}{hint}"
    return f"WorkerDied: the worker process exited with code {exitcode}"


def spawn_can_import_main() -> bool:
    """False when ``__main__`` claims a file that does not exist (``python -``): spawned workers would die."""
    main = sys.modules.get("__main__")
    name = getattr(getattr(main, "__spec__", None), "name", None)
    if name is not None:  # python -m ...: multiprocessing imports it by name
        return True
    path = getattr(main, "__file__", None)
    return path is None or os.path.isfile(path)


class ProcessRunner:
    """``workers`` spawned processes, one scan each at a time; a scan over ``timeout_s`` has its worker killed.

    A killed or dead worker is replaced by a new one. ``max_memory_mb`` caps each worker's address
    space (RLIMIT_AS, POSIX): a scan that needs more fails with MemoryError (an error row).
    """

    def __init__(self, workers: int, *, timeout_s: float | None = None, max_memory_mb: int | None = None) -> None:
        import multiprocessing

        self.workers = workers
        self.timeout_s = timeout_s
        self.max_memory_mb = max_memory_mb
        self.context = multiprocessing.get_context("spawn")  # the same on every platform, no forked threads
        self.pool: list[_Worker] = []

    def _start(self) -> _Worker:
        parent, child = self.context.Pipe()
        process = self.context.Process(target=_worker_main, args=(child, self.max_memory_mb), daemon=True,
                                       name="manholescan-worker")
        process.start()
        child.close()
        return _Worker(process, parent)

    def _stop(self, worker: _Worker, *, kill: bool = False) -> None:
        if not kill:
            try:
                worker.conn.send(None)
            except OSError:
                pass
            worker.process.join(STOP_GRACE_S)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        worker.conn.close()

    def _replace(self, worker: _Worker, *, kill: bool) -> None:
        self._stop(worker, kill=kill)
        self.pool[self.pool.index(worker)] = self._start()

    def results(self, tasks: Iterator[Task]) -> Iterator[tuple[Task, Outcome]]:
        from multiprocessing.connection import wait

        self.pool = [self._start() for _ in range(self.workers)]
        more = True
        try:
            while True:
                for worker in self.pool:  # give each idle worker a task
                    if more and worker.ready and worker.task is None:
                        task = next(tasks, None)
                        if task is None:
                            more = False
                            break
                        worker.conn.send(task)
                        worker.task, worker.started = task, time.monotonic()
                busy = [w for w in self.pool if w.task is not None]
                if not more and not busy:
                    return
                waiting = {w.conn: w for w in self.pool if not w.ready or w.task is not None}
                sentinels = {w.process.sentinel: w for w in waiting.values()}
                ready = wait([*waiting, *sentinels], timeout=self._wait_s(busy))
                yield from self._collect(ready, waiting, sentinels)
                yield from self._expire()
        finally:
            for worker in self.pool:
                self._stop(worker, kill=worker.task is not None)
            self.pool = []

    def _wait_s(self, busy: list[_Worker]) -> float | None:
        """Until the earliest deadline of the scans in flight (None: no timeout)."""
        if self.timeout_s is None or not busy:
            return None
        return max(0.0, min(w.started for w in busy) + self.timeout_s - time.monotonic())

    def _collect(self, ready: list[Any], waiting: dict[Any, _Worker], sentinels: dict[Any, _Worker]
                 ) -> Iterator[tuple[Task, Outcome]]:
        """Results and deaths of the workers whose pipe or process sentinel is ready."""
        for worker in dict.fromkeys(waiting.get(h) or sentinels[h] for h in ready):  # each worker once
            closed = yield from self._drain(worker)
            if closed or not worker.process.is_alive():
                yield from self._bury(worker)

    def _drain(self, worker: _Worker) -> Iterator[tuple[Task, Outcome]]:
        """Every complete message a worker has sent; returns True once its pipe is closed (it died)."""
        while True:
            try:
                if not worker.conn.poll():
                    return False
                kind, payload = worker.conn.recv()
            except (EOFError, OSError):
                return True
            if kind == "ready":
                worker.ready = True
            elif kind == "failed":
                if self.max_memory_mb and "max-memory-mb" in payload:
                    raise InputError(payload.split(": ", 1)[-1])
                raise RuntimeError(f"a worker process cannot start: {payload}")
            else:
                task, worker.task = worker.task, None
                yield task, payload

    def _bury(self, worker: _Worker) -> Iterator[tuple[Task, Outcome]]:
        """Replace a dead worker; an error row for the scan it was running, if any."""
        worker.process.join(STOP_GRACE_S)
        if not worker.ready:
            raise RuntimeError(f"a worker process cannot start ({_death_text(worker.process.exitcode)})")
        task, exitcode = worker.task, worker.process.exitcode
        self._replace(worker, kill=True)
        if task is not None:
            yield task, Outcome(blank_row(task, _death_text(exitcode)))

    def _expire(self) -> Iterator[tuple[Task, Outcome]]:
        """Kill and replace the workers whose scan ran past the timeout; an error row for each."""
        if self.timeout_s is None:
            return
        now = time.monotonic()
        for worker in list(self.pool):
            if worker.task is not None and now - worker.started >= self.timeout_s:
                task = worker.task
                self._replace(worker, kill=True)
                yield task, Outcome(blank_row(task, timeout_text(self.timeout_s), self.timeout_s))


# --------------------------------------------------------------------------------------- Dask


def _dask() -> Any:
    try:
        import distributed
    except ImportError:
        raise InputError(DASK_MISSING) from None
    return distributed


def _dask_setup() -> None:
    """Run on every Dask worker (and every restarted one): one BLAS thread, the pipeline imported."""
    init_worker()
    warm_up()


class DaskRunner:
    """Scans submitted to a Dask cluster (``tcp://HOST:PORT``); the client keeps the journal.

    At most one scan per worker thread is in flight (two without a timeout), so a scan starts about
    when it is submitted and its timeout counts from then. A scan over the timeout is an error row; the
    worker running it is restarted through its nanny (``Client.restart_workers``) to free the thread,
    and Dask reruns the other scans that worker held.
    """

    def __init__(self, address: str, *, timeout_s: float | None = None) -> None:
        distributed = _dask()
        self.timeout_s = timeout_s
        try:
            self.client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, ValueError, TypeError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {address}: {error_text(exc)}") from None
        try:
            self.client.register_plugin(_SetupPlugin(), name="manholescan-setup")
            threads = sum(self.client.nthreads().values())
        except BaseException:
            self.client.close()
            raise
        if threads < 1:
            self.client.close()
            raise InputError(f"the Dask scheduler at {address} has no workers")
        self.slots = threads if timeout_s is not None else 2 * threads

    def close(self) -> None:
        self.client.close()

    def results(self, tasks: Iterator[Task]) -> Iterator[tuple[Task, Outcome]]:
        distributed = _dask()
        flying: dict[Any, tuple[Task, float]] = {}
        more = True
        try:
            while True:
                while more and len(flying) < self.slots:
                    task = next(tasks, None)
                    if task is None:
                        more = False
                        break
                    future = self.client.submit(run_scan, task, pure=False, key=f"manholescan-scan-{task.index}-"
                                                f"{os.urandom(4).hex()}")
                    flying[future] = (task, time.monotonic())
                if not flying:
                    return
                try:
                    with self.client.as_current():  # wait() asks for the current client; ours is not the default
                        done = distributed.wait(list(flying), timeout=self._wait_s(flying),
                                                return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    done = set()
                for future in done:
                    task, _ = flying.pop(future)
                    yield task, self._outcome(future, task)
                yield from self._expire(flying)
        finally:
            for future in flying:
                future.cancel()

    def _wait_s(self, flying: dict[Any, tuple[Task, float]]) -> float | None:
        if self.timeout_s is None:
            return None
        return max(0.05, min(s for _, s in flying.values()) + self.timeout_s - time.monotonic())

    @staticmethod
    def _outcome(future: Any, task: Task) -> Outcome:
        try:
            return future.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker (KilledWorker), a task that could not run
            return Outcome(blank_row(task, error_text(exc)))

    def _expire(self, flying: dict[Any, tuple[Task, float]]) -> Iterator[tuple[Task, Outcome]]:
        if self.timeout_s is None:
            return
        now = time.monotonic()
        late = [f for f, (_, started) in flying.items() if now - started >= self.timeout_s]
        if not late:
            return
        keys = {f.key for f in late}
        holders = [w for w, held in self.client.processing().items() if keys & set(held)]
        for future in late:
            task, _ = flying.pop(future)
            future.cancel()
            yield task, Outcome(blank_row(task, timeout_text(self.timeout_s), self.timeout_s))
        if holders:
            try:
                self.client.restart_workers(holders, raise_for_error=False)
            except Exception as exc:  # noqa: BLE001 - e.g. workers without a nanny
                print(f"manholescan batch: could not restart Dask worker(s) {', '.join(holders)}: "
                      f"{error_text(exc)}", file=sys.stderr, flush=True)


def _setup_plugin_class() -> type:
    from distributed.diagnostics.plugin import WorkerPlugin

    class SetupPlugin(WorkerPlugin):
        """Runs ``_dask_setup`` on each worker when it starts."""

        def setup(self, worker: Any) -> None:
            _dask_setup()

    return SetupPlugin


def _SetupPlugin() -> Any:  # noqa: N802 - built lazily: distributed is an optional extra
    return _setup_plugin_class()()
