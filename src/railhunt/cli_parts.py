"""Parts of the command line that its command modules share (the output directory, the checks of
positive options, the Dask scheduler, the progress bar): below :mod:`railhunt.cli`, which
imports every command module, so that :mod:`railhunt.cli_assess` reaches them without a circle."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from railhunt.errors import RailhuntInputError


def output_dir(out: Path) -> Path:
    """``--out``, created; a path that cannot be a directory is a one-line error."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RailhuntInputError(f"{out}: cannot create output directory ({exc.strerror})") from None
    if not out.is_dir():
        raise RailhuntInputError(f"{out}: output path is not a directory")
    return out


def positive_option(option: str, value: float, unit: str) -> float:
    """``value`` of ``option`` [``unit``], which must be finite and > 0 (a one-line error otherwise)."""
    if not (np.isfinite(value) and value > 0):
        raise RailhuntInputError(f"{option} must be > 0 [{unit}], got {value:g}")
    return value


def scheduler_option(stack, scheduler: Optional[str], connect_timeout: float, workers: Optional[int] = None):
    """What the library takes as ``scheduler``: None (a local cluster), "serial", or a Client
    connected here, before anything runs (closed with ``stack``)."""
    positive_option("--connect-timeout", connect_timeout, "s")
    if workers is not None and workers < 1:
        raise RailhuntInputError(f"--workers must be at least 1, got {workers}")
    if scheduler is None or scheduler == "serial":
        if scheduler == "serial" and workers is not None:
            raise RailhuntInputError("--workers does not apply to --scheduler serial")
        return scheduler
    if workers is not None:
        raise RailhuntInputError("--workers sizes the local cluster; a scheduler given by --scheduler has its own workers")
    from railhunt.dynamics.sweep import connect_scheduler

    client = connect_scheduler(scheduler, timeout=connect_timeout)
    stack.callback(client.close)
    return client


def progress_bar(label: str):
    """A progress bar of done/total on stderr, shown only on a terminal: (the bar, its callback)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TimeElapsedColumn(), console=console, transient=True, disable=not console.is_terminal)
    task = progress.add_task(label, total=None)
    return progress, (lambda done, total: progress.update(task, completed=done, total=total))
