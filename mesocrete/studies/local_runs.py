"""How a study run on this machine (the CLI, a notebook) runs its independent simulations.

Runs too small for the solver's threads (fewer edges than explicit.PARALLEL_MIN_EDGES,
which run on one thread) go side by side, one process per core: this process and
worker processes beside it (`processes` in all) each take the next run nobody has taken
yet whenever they are free, from a counter they share, so a process that starts late or
draws longer runs takes fewer. Larger runs keep the threads and run in this process, one
after another, once the small ones are done. `in_worker_process` is the one place that
decides.

    rows = run_all(seed_row, specs, on_result=print_row)

The results come back in the order of the items, each equal to what the same task gives
in this process: every process runs the same code on the same spec with one thread, and
the solver's results do not depend on the thread count (fixed-order gathers, tested).
`on_result(index, result)` is called in that order too, by this process between its own
runs; the first failing item, in that order, raises its own exception, as running the
items one after another would (the items after it may have run). On any exception,
Ctrl-C included, the workers are terminated before it propagates; a worker that dies
without reporting its run raises WorkerDied.

The workers are forked where that is safe (`start_method`): no thread but this one, and
numba's threading layer not started yet, as in `mesocrete study seeds`, whose workers
then start with this process's imports at once (`mesocrete study convergence` warms its
kernels up first, which starts the layer). Otherwise they are spawned: GNU OpenMP
does not survive a fork (threading_layers), and forking a process with other threads
can copy a lock one of them holds. Before a fork this process imports the solver and
sets up numba's compiler registries once, so that forked workers start with them; each
worker then loads the kernels themselves from numba's cache on its first run, as this
process does. Like any
multiprocessing code, a script that calls a study must guard its top level with
`if __name__ == "__main__":`, since a spawned worker imports the script that started it.

The worker service (worker/) fans a study out over RQ workers instead; this module is
for the runs a study makes locally.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import multiprocessing.process
import os
import pickle
import queue
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from ..spec import SpecimenSpec

Item = TypeVar("Item")
Result = TypeVar("Result")

#: Network edges per Voronoi cell: a cell has about six neighbours and each facet is shared
#: by two cells (2.85–3.0 measured on the presets C1–C5, DT, TPB, BX, HSC).
EDGES_PER_CELL = 3.0

#: (position, True, result, None) or (position, False, exception, its traceback) of one
#: run, from a worker; None: the worker has taken its last run.
_Outcome = tuple[int, bool, Any, str | None]


class WorkerDied(RuntimeError):
    """A worker process ended before it reported every run it had taken."""


def in_worker_process(spec: SpecimenSpec) -> bool:
    """Whether a run of `spec` goes side by side with the other small runs, here or in a
    worker process (True), or runs here alone with the solver's threads (False).

    A network below explicit.PARALLEL_MIN_EDGES is solved on one thread (a second one
    costs more than it gains), so one such run leaves the other cores idle: several of
    them side by side in processes use them. A larger run already uses every core through
    its threads; next to other runs it would only compete for them, so it runs alone.
    The edges are estimated from the spec (EDGES_PER_CELL), so deciding builds no mesh; a
    wrong guess near the threshold costs speed, never a different result.
    """
    from ..mechanics.explicit import PARALLEL_MIN_EDGES

    return EDGES_PER_CELL * spec.geometry.estimated_cells < PARALLEL_MIN_EDGES


def available_cores() -> int:
    """The cores one threaded run would use (numba's thread count: the cores this process
    may run on, or NUMBA_NUM_THREADS): the number of processes side by side by default."""
    import numba

    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def start_method() -> str:
    """How workers start from this process now: 'fork' where no thread but this one runs
    and numba's threading layer has not started (not imported, or numba.threading_layer()
    raises: no parallel kernel or thread count has started it), else 'spawn'."""
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return "spawn"
    if "numba" not in sys.modules:
        return "fork"
    import numba

    try:
        numba.threading_layer()
    except ValueError:
        return "fork"
    return "spawn"


def run_all(task: Callable[[Item], Result], items: Sequence[Item], *,
            spec_of: Callable[[Item], SpecimenSpec] = lambda item: item,
            on_result: Callable[[int, Result], None] | None = None,
            processes: int | None = None, warm_up: bool = False) -> list[Result]:
    """[task(item) for item in items], the items that `in_worker_process(spec_of(item))`
    picks run side by side in `processes` processes, this one and processes − 1 workers
    (default available_cores(); 1: every item here, one after another). `task` must be a
    module-level function and items and results picklable. warm_up: each worker first
    compiles or loads every kernel (simulation.warm_up), so that no run's measured time
    holds loading them; this process is the caller's to warm up.
    """
    items = list(items)
    processes = available_cores() if processes is None else processes
    if processes < 1:
        raise ValueError(f"processes must be at least 1, not {processes}")
    small = [index for index, item in enumerate(items) if in_worker_process(spec_of(item))]
    workers = min(processes, len(small)) - 1
    runs = _Runs(items, on_result)
    if workers >= 1:      # else nothing to run side by side: no process to start
        side_by_side = _SideBySide(task, items, small, warm_up)
        try:
            side_by_side.start(workers)
            side_by_side.run(runs)
        except BaseException:
            side_by_side.terminate()
            raise
        runs.report()
    # The items not run yet, here in order: every item without workers, else the larger
    # runs, each with every core to itself.
    while not runs.complete():
        index = runs.next_to_report()
        runs.record(index, *_outcome(task, items[index]))
        runs.report()
    return runs.results


class _Runs:
    """The outcomes known so far, reported in the order of the items."""

    def __init__(self, items: list, on_result: Callable[[int, Any], None] | None) -> None:
        self.items = items
        self.on_result = on_result
        self.results: list = []
        self.outcomes: dict[int, tuple[bool, Any]] = {}
        self.failed = False

    def record(self, index: int, succeeded: bool, value: Any) -> None:
        self.outcomes[index] = (succeeded, value)
        self.failed = self.failed or not succeeded

    def next_to_report(self) -> int:
        return len(self.results)

    def complete(self) -> bool:
        return len(self.results) == len(self.items)

    def report(self) -> None:
        """on_result for each item whose outcome and whose predecessors' are known; the
        first failure among them raises its exception."""
        while not self.complete() and self.next_to_report() in self.outcomes:
            index = self.next_to_report()
            succeeded, value = self.outcomes.pop(index)
            if not succeeded:
                raise value
            self.results.append(value)
            if self.on_result is not None:
                self.on_result(index, value)


def _outcome(task: Callable[[Item], Result], item: Item) -> tuple[bool, Any]:
    """(True, task(item)) or (False, the exception it raised); KeyboardInterrupt and the
    other BaseExceptions propagate at once."""
    try:
        return True, task(item)
    except Exception as error:
        return False, error


class _SideBySide:
    """The items `small` (indices into `items`) in this process and worker processes:
    each takes the next one nobody has taken from a counter the processes share, and the
    workers send each outcome here."""

    def __init__(self, task: Callable, items: list, small: list[int], warm_up: bool) -> None:
        self.task, self.items, self.small, self.warm_up = task, items, small, warm_up
        self.context = multiprocessing.get_context(start_method())
        # positions in `small`; this process takes the first, before any worker starts,
        # so that a worker's start never delays it
        self.counter = self.context.Value("q", 1)
        self.started: list[multiprocessing.process.BaseProcess] = []
        self.connections: dict[multiprocessing.connection.Connection, _Worker] = {}
        self.recorded: set[int] = set()     # positions whose outcome is known here

    def start(self, n: int) -> None:
        if self.context.get_start_method() == "fork":
            _prepare_fork()
        for _ in range(n):
            here, there = self.context.Pipe(duplex=False)
            process = self.context.Process(
                target=_worker, args=(self.task, [self.items[index] for index in self.small],
                                      self.counter, there, os.getpid(), self.warm_up))
            self.started.append(process)
            process.start()
            there.close()       # the worker's end, closed here: EOF once the worker ends
            self.connections[here] = _Worker(process)

    def run(self, runs: _Runs) -> None:
        """Returns with every taken item recorded (all of them unless one failed) and
        every worker ended."""
        small, position = self.small, 0
        with _one_thread():
            while position < len(small) and not runs.failed:
                runs.record(small[position], *_outcome(self.task, self.items[small[position]]))
                self.recorded.add(position)
                self._receive(runs, block=False)
                runs.report()
                position = len(small) if runs.failed else _take(self.counter)
        taken = _stop(self.counter, len(small))
        # the workers finish the runs they have taken
        while self.connections and len(self.recorded) < taken:
            self._receive(runs, block=True)
            runs.report()
        # and end; one still starting (spawned, warming up) has taken none: not waited for
        self.terminate()

    def terminate(self) -> None:
        """Terminate every worker that was started and has not ended, and wait until each
        has ended (killed after 10 s). Only this thread reaps the workers, so a worker not
        yet reaped keeps its pid, and signalling it can hit no other process."""
        started = [process for process in self.started if process.pid is not None]
        for process in started:
            if process.exitcode is None:
                process.terminate()
        for process in started:
            process.join(timeout=10)
            if process.exitcode is None:
                process.kill()
                process.join(timeout=10)
        for connection in self.connections:
            connection.close()
        self.connections.clear()

    def _receive(self, runs: _Runs, *, block: bool) -> None:
        """Record every outcome the workers have sent (block: wait for at least one
        message or a worker's end first). A worker that has ended leaves `connections`;
        one that ended before saying it was done raises WorkerDied."""
        timeout = None if block else 0
        while self.connections and (
                ready := multiprocessing.connection.wait(list(self.connections), timeout)):
            timeout = 0
            for connection in ready:
                worker = self.connections[connection]
                try:
                    message: _Outcome | None = pickle.loads(connection.recv_bytes())
                except EOFError:
                    worker.process.join()
                    del self.connections[connection]
                    connection.close()
                    if worker.process.exitcode != 0 or not worker.done:
                        raise WorkerDied(
                            f"worker process {worker.process.pid} ended (exit code "
                            f"{worker.process.exitcode}) before reporting its runs") from None
                    continue
                if message is None:
                    worker.done = True
                    continue
                position, succeeded, value, remote_traceback = message
                if remote_traceback is not None:    # shown below the exception's own
                    value.__cause__ = _RemoteTraceback(remote_traceback)
                runs.record(self.small[position], succeeded, value)
                self.recorded.add(position)


def _prepare_fork() -> None:
    """What every forked worker needs, done here once before the fork so that each starts
    with it: the solver's modules (0.12 s CPU to import in each worker) and numba's
    lowering registries, which numba sets up on a process's first kernel, even one loaded
    from its cache (0.1 s CPU, most of the cost of loading the kernels). Starts no thread
    (fork stays safe); where numba's internals differ, each process sets the registries
    up on its first kernel as before."""
    from .. import simulation  # noqa: F401

    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except (ImportError, AttributeError):
        pass


def _take(counter) -> int:
    """The position of the next item nobody has taken (past the last: none left)."""
    with counter.get_lock():
        position = counter.value
        counter.value = position + 1
    return position


def _stop(counter, n_items: int) -> int:
    """No process takes another item; returns how many were taken."""
    with counter.get_lock():
        taken = min(counter.value, n_items)
        counter.value = max(counter.value, n_items)
    return taken


class _Worker:
    def __init__(self, process: multiprocessing.process.BaseProcess) -> None:
        self.process = process
        self.done = False      # it has said that it takes no more items


@contextlib.contextmanager
def _one_thread() -> Iterator[None]:
    """numba on one thread in this process while its runs go side by side with the
    workers' (as _start_worker sets it there)."""
    import numba

    from ..mechanics import threading_layers

    threading_layers.configure()       # before the layer starts, as simulate would
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def _worker(task: Callable, items: list, counter, connection: multiprocessing.connection.Connection,
            parent_pid: int, warm_up: bool) -> None:
    """A worker: takes items from `counter` and sends each outcome, then None, to
    `connection`, until none is left or one has failed."""
    _start_worker(parent_pid, warm_up)
    outbox: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
    # A thread sends, so that a large result waiting for the parent (busy with its own
    # run) does not hold up the next run here.
    sender = threading.Thread(target=_send_all, args=(outbox, connection))
    sender.start()
    try:
        while (position := _take(counter)) < len(items):
            try:
                outcome: _Outcome = (position, True, task(items[position]), None)
            except BaseException as error:
                outcome = (position, False, error, "".join(traceback.format_exception(error)))
            outbox.put(_pickled(outcome))
            if not outcome[1]:
                break
        outbox.put(pickle.dumps(None))
    finally:
        outbox.put(None)
        sender.join()
    connection.close()
    sys.stdout.flush()
    sys.stderr.flush()
    # Nothing is left to clean up: skip the interpreter's teardown of numba, LLVM and the
    # modules, which the parent would otherwise wait for.
    os._exit(0)


def _send_all(outbox: queue.SimpleQueue, writer: multiprocessing.connection.Connection) -> None:
    while (message := outbox.get()) is not None:
        writer.send_bytes(message)


def _pickled(outcome: _Outcome) -> bytes:
    """The outcome as bytes; one that does not pickle becomes the failure saying so."""
    try:
        return pickle.dumps(outcome)
    except Exception as error:
        position, succeeded, value, remote_traceback = outcome
        what = "result" if succeeded else f"exception {value!r}"
        return pickle.dumps((position, False, RuntimeError(
            f"the {what} of item {position} cannot be sent from its worker process: "
            f"{error}"), remote_traceback))


class _RemoteTraceback(Exception):
    """The traceback of an exception in a worker (exceptions pickle without theirs)."""

    def __init__(self, text: str) -> None:
        super().__init__(f'\n"""\n{text}"""')


def _start_worker(parent_pid: int, warm_up: bool) -> None:
    """A worker's start: one numba thread, Ctrl-C left to the parent, ends with it."""
    # Ctrl-C reaches the whole process group: the parent terminates the workers, which
    # would otherwise each print a KeyboardInterrupt traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _end_with_parent(parent_pid)
    # One thread whatever the run: the cores are shared out between the processes. The
    # solver already uses one for these runs; this holds where the estimate is wrong.
    # Set before numba is imported, its threading layer starts no idle threads (numba is
    # imported already where the script that started the study imports it, or where this
    # worker was forked after the study imported it).
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    from ..mechanics import threading_layers

    threading_layers.configure()
    numba.set_num_threads(1)
    if warm_up:
        from ..simulation import warm_up as load_kernels

        load_kernels()


def _end_with_parent(parent_pid: int) -> None:
    """Linux: SIGTERM when the parent dies (killed, so it cannot terminate its workers);
    a worker must not keep a core busy for a study nobody waits for."""
    if not sys.platform.startswith("linux"):
        return
    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:     # the parent died before prctl
        os._exit(1)
