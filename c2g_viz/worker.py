"""A background worker that runs only the newest job: what keeps the latent slider responsive."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

log = logging.getLogger(__name__)


class LatestWorker:
    """One background thread that runs only the newest submitted job, and ``idle()`` while nothing is pending."""

    def __init__(self, name: str, idle: Callable[[], bool] | None = None) -> None:
        self._cv = threading.Condition()
        self._job: Callable[[], None] | None = None
        self._busy = False
        self._stop = False
        self._woken = False
        self._idle = idle
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: Callable[[], None]) -> None:
        """Queue ``job``, replacing any job not started yet."""
        with self._cv:
            self._job = job
            self._cv.notify_all()

    def wake(self) -> None:
        """Restart idle work that had finished (new state to pre-compute) without touching a pending job."""
        with self._cv:
            self._woken = True
            self._cv.notify_all()

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until no job is pending or running (idle work is not waited for)."""
        end = time.monotonic() + timeout
        with self._cv:
            while self._job is not None or self._busy:
                if not self._cv.wait(max(0.0, end - time.monotonic())):
                    return False
        return True

    def stop(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()

    def _loop(self) -> None:
        idle_done = False
        while True:
            with self._cv:
                while self._job is None and not self._stop and (idle_done or self._idle is None):
                    if self._woken:
                        idle_done, self._woken = False, False
                    else:
                        self._cv.wait()
                if self._stop:
                    return
                self._woken = False  # a job or the idle work runs now: either way the wake is answered
                job, self._job = self._job, None
                self._busy = job is not None
            try:
                if job is not None:
                    job()
                    idle_done = False
                else:
                    assert self._idle is not None
                    idle_done = not self._idle()
            except Exception:  # a failing job must not kill the worker
                log.exception("viewer background job failed")
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()
