"""``atqc worker``: claim queued runs, adjust them, write their results; repeat.

The loop only talks to :mod:`qc.runs.queue` and :mod:`qc.runs.process`; it never sees SQL. A
heartbeat thread renews the claim's lease and publishes progress. A solver error fails that run
for good (the block cannot be adjusted as configured); any other error fails the attempt and
the run is queued again, after a back-off that doubles with each attempt, until its attempts
are used up. A lost database connection is retried with back-off, also when the results of a
run are being written. SIGTERM (or SIGINT) gives the current run back to the queue and stops.
The results are written under the claim (the database refuses them from anyone else).
"""

from __future__ import annotations

import math
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import psycopg

from qc.database.connection import conninfo, url_with
from qc.errors import AtqcError, DatabaseError
from qc.runs import queue
from qc.runs.queue import Claim

WORKER_ROLE = "atqc_worker"
HEARTBEAT_SECONDS = 2.0
"""Longest time between heartbeats (progress is published with them)."""


class Stopping(BaseException):
    """Raised in the main thread by SIGTERM / SIGINT."""


class LeaseLost(AtqcError):
    """Another worker took the run over (this worker's lease expired)."""


def worker_url(url: str) -> str:
    """The URL the worker connects with: ``ATQC_WORKER_DATABASE_URL``, else ``url`` as the
    ``atqc_worker`` role (the private cluster's peer authentication lets its owner in)."""
    given = os.environ.get("ATQC_WORKER_DATABASE_URL")
    if given:
        return given
    return url_with(url, user=WORKER_ROLE)


@dataclass
class Progress:
    """What the run is doing, published by the heartbeat (phase, iteration, sigma0, rounds);
    a new phase is published at once (``phase_changed``), the rest at the heartbeat's pace."""

    values: dict[str, Any] = field(default_factory=lambda: {"phase": "claimed"})
    lock: threading.Lock = field(default_factory=threading.Lock)
    phase_changed: threading.Event = field(default_factory=threading.Event)

    def update(self, **values: Any) -> None:
        clean = {k: None if isinstance(v, float) and not math.isfinite(v) else v
                 for k, v in values.items()}
        with self.lock:
            new_phase = "phase" in clean and clean["phase"] != self.values.get("phase")
            self.values.update(clean)
        if new_phase:
            self.phase_changed.set()

    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return dict(self.values)


Process = Callable[[str, Claim, Progress], None]
"""Adjusts a claimed run and stores its results (asserting the claim first,
:func:`queue.assert_claim`, and calling :func:`queue.succeed` in the results' transaction):
``process(url, claim, progress)``."""


@dataclass
class Worker:
    url: str
    process: Process
    lease_seconds: float = 60.0
    poll_seconds: float = 1.0
    name: str = field(default_factory=lambda: f"{socket.gethostname()}:{os.getpid()}")
    log: Callable[[str], None] = print
    retry_seconds: float = 30.0
    """Back-off before a failed attempt is claimed again: this, doubled for each attempt."""

    def run(self, once: bool = False, drain: bool = False) -> int:
        """Work until stopped (``once``: until one run is processed; ``drain``: until
        nothing is left to claim). Returns the number of runs that succeeded."""
        done = 0
        previous = _install_signal_handlers()
        try:
            while True:
                claim = self._claim_with_backoff()
                if claim is None:
                    if drain:
                        return done
                    time.sleep(self.poll_seconds)
                    continue
                done += self._work(claim)
                if once:
                    return done
        except Stopping:
            self.log(f"worker {self.name}: stopped")
            return done
        finally:
            _restore_signal_handlers(previous)

    def _connect(self) -> psycopg.Connection:
        return psycopg.connect(conninfo(self.url), autocommit=True)

    def _claim_with_backoff(self) -> Claim | None:
        delay = 0.5
        while True:
            try:
                with self._connect() as conn:
                    return queue.claim(conn, self.name, self.lease_seconds)
            except psycopg.OperationalError as exc:
                reason = str(exc).strip().splitlines()[0]
                self.log(f"worker {self.name}: database unavailable ({reason}); "
                         f"retry in {delay:g} s")
                time.sleep(delay)
                delay = min(delay * 2, 30.0)

    def _work(self, claim: Claim) -> bool:
        """Process one claimed run; True when it succeeded."""
        progress = Progress()
        try:
            self.log(f"worker {self.name}: run {claim.run_id} (block {claim.block_id}), "
                     f"attempt {claim.attempt}/{claim.max_attempts}")
            with self._heartbeat(claim, progress):
                _stopping_surfaced(self.process, self.url, claim, progress)
            self.log(f"worker {self.name}: run {claim.run_id} succeeded")
            return True
        except Stopping:
            self._finish(lambda c: queue.release(c, claim))
            self.log(f"worker {self.name}: run {claim.run_id} released")
            raise
        except LeaseLost:
            self.log(f"worker {self.name}: run {claim.run_id}: lease lost, results discarded")
        except Exception as exc:
            final = is_final(exc)
            # atqc's own errors say what happened; others keep their traceback's last lines
            message = str(exc) if final or isinstance(exc, AtqcError) else _describe(exc)
            delay = self.retry_seconds * 2 ** (claim.attempt - 1)
            status = self._finish(lambda c: queue.fail(c, claim, message, final, delay))
            again = f" (again in {delay:g} s at the earliest)" if status == "queued" else ""
            self.log(f"worker {self.name}: run {claim.run_id} {status or 'lost'}{again}: "
                     f"{message}")
        return False

    def _finish(self, change: Callable[[psycopg.Connection], Any]) -> Any:
        try:
            with self._connect() as conn:
                return change(conn)
        except psycopg.OperationalError:
            return None  # the lease expires and another attempt follows

    @contextmanager
    def _heartbeat(self, claim: Claim, progress: Progress) -> Iterator[None]:
        stop = threading.Event()

        def beat() -> None:
            interval = min(self.lease_seconds / 3, HEARTBEAT_SECONDS)
            while True:
                progress.phase_changed.wait(interval)
                progress.phase_changed.clear()
                if stop.is_set():
                    return
                try:
                    with self._connect() as conn:
                        if not queue.heartbeat(conn, claim, self.lease_seconds,
                                               progress.snapshot()):
                            return
                except Exception as exc:  # the lease must not lapse silently: keep beating
                    self.log(f"worker {self.name}: heartbeat of run {claim.run_id}: {exc}")
                    continue

        thread = threading.Thread(target=beat, name=f"heartbeat-{claim.run_id}", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            progress.phase_changed.set()
            thread.join()


def is_final(exc: BaseException) -> bool:
    """Errors that another attempt would repeat: the solver's own and atqc's domain errors
    (not database errors, which may pass)."""
    from solver.errors import SolverError

    return isinstance(exc, SolverError) or (isinstance(exc, AtqcError)
                                            and not isinstance(exc, DatabaseError))


def _describe(exc: BaseException) -> str:
    lines = traceback.format_exception(exc)
    return f"{type(exc).__name__}: {exc}\n" + "".join(lines[-6:])


def _stopping_surfaced(process: Process, url: str, claim: Claim, progress: Progress) -> None:
    """``process(...)``, with a :class:`Stopping` that a signal raised inside compiled
    (numba) code, where it surfaces as a ``SystemError`` whose context it is, re-raised."""
    try:
        process(url, claim, progress)
    except Exception as exc:
        cause: BaseException | None = exc
        while cause is not None:
            if isinstance(cause, Stopping):
                raise cause from None
            cause = cause.__cause__ or cause.__context__
        raise


def _raise_stopping(signum: int, frame: object) -> None:
    for s in (signal.SIGTERM, signal.SIGINT):  # once: a second signal must not cut the release
        signal.signal(s, signal.SIG_IGN)
    raise Stopping(signal.Signals(signum).name)


def _install_signal_handlers() -> dict[int, Any]:
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.signal(s, _raise_stopping) for s in (signal.SIGTERM, signal.SIGINT)}


def _restore_signal_handlers(previous: dict[int, Any]) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)
