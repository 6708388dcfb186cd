"""Worker pools: results like a loop's, a task's error as itself, and a killed worker as an error, never a hang."""

from __future__ import annotations

import os
import threading

import pytest

from c2g_core.workers import WorkerDiedError, process_map


def test_results_are_those_of_a_loop_in_order_or_as_they_finish() -> None:
    items = [-3, 5, -7, 0, 2, -1]
    assert list(process_map(abs, items, workers=2, chunksize=2)) == [abs(x) for x in items]
    assert sorted(process_map(abs, items, workers=2, ordered=False)) == sorted(abs(x) for x in items)


def test_a_failing_task_raises_its_own_error() -> None:
    with pytest.raises(ValueError, match="invalid literal"):
        list(process_map(int, ["1", "x"], workers=2))


@pytest.mark.parametrize("ordered", [True, False])
def test_a_killed_worker_is_an_error_not_a_hang(ordered: bool) -> None:
    """``os._exit`` ends the worker as the kernel's OOM killer would, without returning; multiprocessing.Pool
    waited forever for that task."""
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            list(process_map(os._exit, [3, 3], workers=2, ordered=ordered))
            outcome.append(None)
        except BaseException as err:  # noqa: BLE001 (handed to the test thread)
            outcome.append(err)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout=120)
    assert not thread.is_alive(), "the pool hung on a dead worker"
    assert isinstance(outcome[0], WorkerDiedError)
    assert "memory" in str(outcome[0]) and "fewer workers" in str(outcome[0])
