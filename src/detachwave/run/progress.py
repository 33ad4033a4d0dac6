"""Progress of long runs: simulated time, steps/s and ETA (rich in the CLI; silent in library calls)."""
from __future__ import annotations

import contextlib
import time


@contextlib.contextmanager
def progress_reporter(enabled: bool, setup):
    """Yields ``report(t, t_end, steps, wall)`` or None when disabled."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (TextColumn("[bold]simulating"), BarColumn(),
               TextColumn("t = {task.fields[t_ms]:.3f} / {task.fields[end_ms]:.3f} ms"),
               TextColumn("{task.fields[rate]:,.0f} steps/s"), TimeRemainingColumn())
    end = setup.schedule.end
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("run", total=end, t_ms=0.0, end_ms=end * 1e3, rate=0.0)
        last = [0.0]

        def report(t, t_end, steps, wall):
            now = time.perf_counter()
            if now - last[0] < 0.25:
                return
            last[0] = now
            bar.update(task, completed=t, t_ms=t * 1e3, rate=steps / max(wall, 1e-9))

        yield report
        bar.update(task, completed=end)
