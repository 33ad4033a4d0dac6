"""Rich progress of a sweep: points done / failed / running / pending and the ETA."""
from __future__ import annotations


class SweepProgress:
    """Context manager around a rich Progress bar (a no-op with ``enabled=False``).

    Parameters
    ----------
    total : int
        Points to run in this call.
    kept : dict
        ``{"done": n, "failed": m}`` points already complete (skipped), shown in the line.
    """

    def __init__(self, total: int, kept: dict, enabled: bool = True):
        self.total, self.kept, self.enabled = total, dict(kept), enabled
        self.done = self.failed = 0
        self._progress = self._task = None

    def __enter__(self) -> "SweepProgress":
        if self.enabled:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)
            self._progress = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                      TextColumn("{task.description}"), TimeElapsedColumn(),
                                      TextColumn("ETA"), TimeRemainingColumn())
            self._progress.__enter__()
            self._task = self._progress.add_task(self._line(0), total=self.total)
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def _line(self, slots: int) -> str:
        remaining = self.total - self.done - self.failed
        running = min(slots, remaining)
        skipped = self.kept["done"] + self.kept["failed"]
        return (f"[green]{self.done} done[/] [red]{self.failed} failed[/] "
                f"[yellow]{running} running[/] {remaining - running} pending"
                + (f" ({skipped} skipped: already complete or failed)" if skipped else ""))

    def start(self, slots: int) -> None:
        if self._progress is not None:
            self._progress.update(self._task, description=self._line(slots))

    def advance(self, record: dict, slots: int) -> None:
        """Count one finished point (``record["status"]`` 'done' or 'failed')."""
        if record.get("status") == "done":
            self.done += 1
        else:
            self.failed += 1
        if self._progress is not None:
            self._progress.update(self._task, advance=1, description=self._line(slots))
            if record.get("status") != "done":
                self._progress.console.print(f"[red]point {record.get('point')} failed:[/] "
                                             f"{record.get('error_type')}: "
                                             f"{str(record.get('error'))[:300]}")
