"""Worker processes: a spawned pool whose dead worker is an error, not a hang.

Simulation, the robust success test and synthesis fan work out to processes. ``multiprocessing.Pool`` replaces a
worker that the kernel kills (out of memory, a signal) but never finishes the task it held, so the caller waits
forever. :class:`concurrent.futures.ProcessPoolExecutor` marks every pending task broken instead; here that
becomes :class:`WorkerDiedError`, which says what happened and what to do. Processes start with ``spawn``, so
workers do not inherit the caller's threads or torch state, and the calling script needs the
``if __name__ == "__main__":`` guard.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class WorkerDiedError(RuntimeError):
    """A worker process ended without returning its task (killed by the kernel, often for lack of memory)."""


@contextlib.contextmanager
def spawn_pool(
    workers: int, initializer: Callable[..., object] | None = None, initargs: tuple = ()
) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` spawned processes; a worker's death inside the block raises :class:`WorkerDiedError`.

    Leaving the block cancels the tasks not yet started and waits for the running ones.
    """
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=initializer,
        initargs=initargs,
    )  # fmt: skip
    try:
        yield pool
    except BrokenProcessPool as err:
        raise WorkerDiedError(
            f"a worker process died before finishing its task ({err}); the kernel kills a process that runs out "
            "of memory (see `dmesg`). Rerun with fewer workers; commands that checkpoint resume where they stopped"
        ) from err
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def process_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    workers: int,
    *,
    chunksize: int = 1,
    ordered: bool = True,
    initializer: Callable[..., object] | None = None,
    initargs: tuple = (),
) -> Iterator[R]:
    """``fn`` over ``items`` in ``workers`` spawned processes, yielding results as they come.

    Args:
        fn: A module-level function (it is pickled by name).
        items: Its arguments, one per call.
        workers: Number of processes (at least 1).
        chunksize: Items sent to a worker at once (ordered only).
        ordered: Yield in the order of ``items``; else in the order the results finish.
        initializer: Run once in each worker before its first task, with ``initargs``.
        initargs: Arguments of ``initializer``.

    Raises:
        WorkerDiedError: A worker died; the results not yet yielded are lost.
    """
    with spawn_pool(workers, initializer, initargs) as pool:
        if ordered:
            yield from pool.map(fn, items, chunksize=chunksize)
        else:
            futures: list[Future[Any]] = [pool.submit(fn, x) for x in items]
            for fut in as_completed(futures):
                yield fut.result()
