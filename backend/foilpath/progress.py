"""Progress on long work: a tqdm bar on a terminal, a few plain lines otherwise.

A bar redrawn with carriage returns is right on a terminal and wrong in a log or a pipe
(CI, ``make bench-... > log``): hundreds of updates end up on one line.  Every command and
benchmark takes its progress from here, so both cases behave the same everywhere.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

__all__ = ["LineProgress", "progress_bar", "progress_iter"]


class LineProgress:
    """Progress for a stream that is not a terminal: one line at each quarter (and at the
    end), instead of a bar redrawn hundreds of times into a log.

    ``update(n)`` / ``set_postfix_str`` / ``close`` / ``n`` / ``total`` mimic the part of
    tqdm used here; ``total`` may be set later (a job that learns its size as it runs).
    """

    def __init__(self, total: int, stream, desc: str = "", steps: int = 4, unit: str = "run"):
        self.total = int(total)
        self.stream = stream
        self.desc = desc
        self.steps = steps
        self.unit = unit
        self.n = 0
        self._shown = 0
        self._postfix = ""

    def set_postfix_str(self, text: str) -> None:
        self._postfix = text

    def update(self, k: int = 1) -> None:
        self.n += k
        level = self.n * self.steps // max(self.total, 1)
        if level > self._shown:
            self._shown = level
            extra = f" [{self._postfix}]" if self._postfix else ""
            print(f"{self.desc}: {self.n}/{self.total} {self.unit}s{extra}", file=self.stream,
                  flush=True)

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


def _is_tty(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty is not None and isatty())


def progress_bar(total: int, stream, desc: str, unit: str = "run"):
    """tqdm on a terminal, :class:`LineProgress` otherwise."""
    if _is_tty(stream):
        from tqdm import tqdm
        return tqdm(total=total, file=stream, unit=unit, desc=desc, leave=False)
    return LineProgress(total, stream, desc, unit=unit)


def progress_iter(items: Iterable, stream, desc: str, unit: str = "run",
                  total: int | None = None) -> Iterator:
    """Iterate over ``items`` with :func:`progress_bar` (``total`` default ``len(items)``)."""
    items = list(items) if total is None and not hasattr(items, "__len__") else items
    bar = progress_bar(len(items) if total is None else total, stream, desc, unit)
    try:
        for x in items:
            yield x
            bar.update(1)
    finally:
        bar.close()
