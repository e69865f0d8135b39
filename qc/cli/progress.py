"""Feedback on long work, on stderr: a spinner with the stage, iteration, sigma0 and the
elapsed time on a terminal; otherwise one line whenever the stage or round changes."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

from qc.cli.tables import format_cell
from qc.cli.text import clean

PROGRESS_KEYS = ("phase", "stage", "round", "rejected", "adjustment", "iteration", "sigma0")


def progress_line(values: dict[str, Any]) -> str:
    """A QC run's progress as one line: phase, stage, round, rejected, adjustment, ..."""
    keys = [k for k in PROGRESS_KEYS if k in values] + sorted(set(values) - set(PROGRESS_KEYS))
    return ", ".join(f"{k} {format_cell(values[k])}" for k in keys)


def _stderr() -> Console:
    from qc.cli.output import err

    return err


def spinner(console: Console) -> Progress:
    """A one-line progress display: spinner, description, elapsed time (transient)."""
    # markup off: the description holds paths and names as delivered
    return Progress(SpinnerColumn(), TextColumn("{task.description}", markup=False),
                    TimeElapsedColumn(), console=console, transient=True)


class ProgressDisplay:
    """Shows a running QC's progress on stderr (call it with the progress values)."""

    def __init__(self, title: str, console: Console | None = None) -> None:
        self.title = clean(title)
        self.console = console or _stderr()
        self.last: tuple[Any, Any] | None = None
        self.said: str | None = None
        self.started = time.monotonic()
        self.progress = spinner(self.console) if self.console.is_terminal else None
        self.task = self.progress.add_task(self.title) if self.progress else None

    def __enter__(self) -> ProgressDisplay:
        self.started = time.monotonic()
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.progress is not None:
            self.progress.stop()

    def __call__(self, values: dict[str, Any]) -> None:
        line = clean(f"{self.title}: {progress_line(values)}")
        if self.progress is not None and self.task is not None:
            self.progress.update(self.task, description=line)
            return
        key = (values.get("stage"), values.get("round"))
        if key != self.last:
            self.last = key
            elapsed = time.monotonic() - self.started
            self.console.print(f"{line} ({elapsed:.1f} s)", highlight=False, soft_wrap=True)

    def say(self, text: str) -> None:
        """Replace the description (on a terminal), or print ``text`` when it changed."""
        line = clean(f"{self.title}: {text}")
        if self.progress is not None and self.task is not None:
            self.progress.update(self.task, description=line)
        elif line != self.said:
            self.said = line
            self.console.print(line, highlight=False, soft_wrap=True)


@contextmanager
def working(title: str) -> Iterator[None]:
    """A spinner with the elapsed time on stderr while the block runs (terminal only)."""
    console = _stderr()
    if not console.is_terminal:
        yield
        return
    with spinner(console) as progress:
        progress.add_task(clean(title))
        yield
