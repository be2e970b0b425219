"""One runner for every study: a list of independent simulations, run on one core, on
all of this machine's, or on a Ray cluster. ``teleop-study runner`` (``studies.timing``) times a
900-run Z-width on each backend (the README's figures).

A study is a function at a module's top level (so that another process can import it)
and a list of tasks, each a dict of its keyword arguments: ``run(fn, tasks)`` returns
``[fn(**task) for task in tasks]``, in the tasks' order, whatever the backend:

- ``"serial"``: here, one after the other;
- ``"local"`` (the default): a pool of ``workers`` processes (by default one per core
  this process may use), started fresh (``spawn``: safe beside the app's threads) and
  at a lower priority (``nice`` +10), so that a real-time loop here keeps its pace;
- ``"ray"``: one Ray task per run. Unless Ray is running already, ``ray.init()`` starts
  it here with ``workers`` CPUs, or joins the cluster at ``address`` (``"auto"`` or
  ``"ray://head:10001"``). Ray is the optional extra ``cluster``.

Every run is independent and deterministic: its seed, where it has one, is in its task.
So every backend gives the same results, bit for bit (``tests/test_studies.py``).

``progress``: ``True`` for a tqdm bar on stderr, or a function ``progress(done, total)``.
``cancel``: a ``threading.Event``; once it is set the runner starts nothing more, stops
what runs (the local workers are terminated, the Ray tasks cancelled) and raises
``Cancelled`` holding the results that were done.
"""

from __future__ import annotations

import argparse
import importlib
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from multiprocessing.pool import IMapIterator
from typing import Any, TypeVar

from teleop_core.errors import ConfigError

__all__ = [
    "BACKENDS",
    "Cancelled",
    "RAY_MISSING",
    "StudyError",
    "add_arguments",
    "check",
    "cores",
    "run",
]

BACKENDS = ("serial", "local", "ray")
RAY_MISSING = (
    'backend="ray" needs Ray, the optional extra "cluster": pip install -e '
    '".[cluster]" in a checkout, or pip install "teleop-stiffness[cluster]"'
)
POLL = 0.05  # s, how often a waiting runner looks at ``cancel``
NICE = 10  # the local workers' priority, below the caller's

T = TypeVar("T")
Task = dict[str, Any]  # a run's keyword arguments
# ``progress``: a tqdm bar (True), ``progress(done, total)``, or nothing
Progress = bool | Callable[[int, int], object] | None
# a run's index, whether it returned, and its result (else what it raised, as text)
Outcome = tuple[int, bool, Any]


class Cancelled(RuntimeError):
    """A study stopped by its ``cancel`` event: ``done`` maps a task's index to its result."""

    def __init__(self, done: dict[int, Any], total: int) -> None:
        super().__init__(f"study cancelled after {len(done)} of {total} runs")
        self.done, self.total = done, total


class StudyError(RuntimeError):
    """A run of a study raised: which one, with what, and why."""


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def check(
    fn: Callable[..., Any],
    tasks: Iterable[Task],
    backend: str = "local",
    workers: int | None = None,
) -> list[Task]:
    """Refuse a study that cannot run, before anything runs; returns the tasks as a list."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if not callable(fn) or getattr(fn, "__qualname__", "").count("<"):
        raise ConfigError(f"a study's function must be a module-level function, got {fn!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ConfigError(f"workers must be a whole number >= 1, got {workers!r}")
    tasks = list(tasks)
    if not tasks:
        raise ConfigError("a study needs at least one task")
    for i, task in enumerate(tasks):
        if not isinstance(task, dict) or not all(isinstance(k, str) for k in task):
            raise ConfigError(f"task {i} must be a dict of keyword arguments, got {task!r}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise RuntimeError(RAY_MISSING) from None
    return tasks


def run(
    fn: Callable[..., T],
    tasks: Sequence[Task],
    backend: str = "local",
    *,
    workers: int | None = None,
    address: str | None = None,
    progress: Progress = None,
    cancel: threading.Event | None = None,
) -> list[T]:
    """``[fn(**task) for task in tasks]`` on ``backend`` (the module docstring)."""
    tasks = check(fn, tasks, backend, workers)
    fn = _importable(fn)
    total = len(tasks)
    done: dict[int, T] = {}
    report, close = _progress(progress, total, fn.__name__)
    cancel = cancel or threading.Event()
    go = {"serial": _serial, "local": _local, "ray": _ray}[backend]
    try:
        for i, result in go(fn, tasks, workers, address, cancel):
            done[i] = result
            report(len(done))
    finally:
        close()
    if len(done) < total:
        raise Cancelled(done, total)
    return [done[i] for i in range(total)]


def _importable(fn: Callable[..., T]) -> Callable[..., T]:
    """``fn`` as its module's importable name has it (a ``python -m`` module's functions
    are ``__main__``'s, which another process would not find)."""
    if fn.__module__ == "__main__":
        spec = getattr(sys.modules["__main__"], "__spec__", None)
        if spec is not None:
            return getattr(importlib.import_module(spec.name), fn.__qualname__)
    return fn


def _progress(
    progress: Progress, total: int, name: str
) -> tuple[Callable[[int], object], Callable[[], object]]:
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, desc=name, unit="run", file=sys.stderr)
        return (lambda n: bar.update(n - bar.n)), bar.close
    if callable(progress):
        return (lambda n: progress(n, total)), (lambda: None)
    return (lambda n: None), (lambda: None)


def _call(fn: Callable[..., Any], i: int, task: Task) -> Outcome:
    """One run, and its index; what it raised, as text, instead of raising it."""
    try:
        return i, True, fn(**task)
    except Exception as err:  # noqa: BLE001 - reported with the task, in the caller
        return i, False, f"{type(err).__name__}: {err}"


def _failed(fn: Callable[..., Any], i: int, task: Task, why: str) -> StudyError:
    return StudyError(f"run {i} of the study, {fn.__name__}(**{task!r}), failed: {why}")


def _serial(
    fn: Callable[..., Any],
    tasks: list[Task],
    workers: int | None,
    address: str | None,
    cancel: threading.Event,
) -> Iterator[tuple[int, Any]]:
    for i, task in enumerate(tasks):
        if cancel.is_set():
            return
        _, ok, result = _call(fn, i, task)
        if not ok:
            raise _failed(fn, i, task, result)
        yield i, result


def _lower_priority() -> None:
    try:
        os.nice(NICE)
    except OSError:  # not allowed here: run at the caller's priority
        pass


def _star(args: tuple[Callable[..., Any], int, Task]) -> Outcome:
    return _call(*args)


def _next(results: IMapIterator[Outcome], cancel: threading.Event) -> Outcome | None:
    """The pool's next result, or None once ``cancel`` is set (looked at every ``POLL``)."""
    while not cancel.is_set():
        try:
            return results.next(timeout=POLL)
        except multiprocessing.TimeoutError:
            pass
    return None


def _local(
    fn: Callable[..., Any],
    tasks: list[Task],
    workers: int | None,
    address: str | None,
    cancel: threading.Event,
) -> Iterator[tuple[int, Any]]:
    n = min(workers or cores(), len(tasks))
    pool = multiprocessing.get_context("spawn").Pool(n, initializer=_lower_priority)
    try:
        results = pool.imap_unordered(_star, [(fn, i, t) for i, t in enumerate(tasks)])
        for _ in tasks:
            got = _next(results, cancel)
            if got is None:  # cancelled
                return
            i, ok, result = got
            if not ok:
                raise _failed(fn, i, tasks[i], result)
            yield i, result
    finally:
        pool.terminate()
        pool.join()


def _ray(
    fn: Callable[..., Any],
    tasks: list[Task],
    workers: int | None,
    address: str | None,
    cancel: threading.Event,
) -> Iterator[tuple[int, Any]]:
    import ray

    if not ray.is_initialized():
        os.environ.setdefault("RAY_ACCEL_ENV_VAR_OVERRIDE_ON_ZERO", "0")  # no GPUs: no warning
        ray.init(
            address=address,
            num_cpus=None if address else (workers or cores()),
            include_dashboard=False,
            log_to_driver=False,
        )
    remote = ray.remote(_call)
    pending = [remote.remote(fn, i, t) for i, t in enumerate(tasks)]
    try:
        while pending:
            if cancel.is_set():
                return
            ready, pending = ray.wait(pending, num_returns=1, timeout=POLL)
            for ref in ready:
                i, ok, result = ray.get(ref)
                if not ok:
                    raise _failed(fn, i, tasks[i], result)
                yield i, result
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """A study's command-line options: ``--backend``, ``--workers``, ``--address``."""
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="serial, local (all cores, the default) or ray",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes (local) or CPUs (a local Ray); default: every core",
    )
    p.add_argument(
        "--address",
        default=None,
        help='a Ray cluster to join ("auto", "ray://head:10001"); default: start one',
    )
