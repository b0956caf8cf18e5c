"""Progress on a stream that is not a terminal (issue 28 §3): a few whole lines, never a
bar redrawn with carriage returns, in the CLI and in every benchmark."""

from __future__ import annotations

import io
import re
from pathlib import Path

from foilpath.progress import LineProgress, progress_bar, progress_iter

ROOT = Path(__file__).resolve().parents[1]


def test_a_pipe_gets_four_lines_without_carriage_returns():
    buf = io.StringIO()
    assert list(progress_iter(range(317), buf, "planning", unit="plan")) == list(range(317))
    text = buf.getvalue()
    assert "\r" not in text
    assert text.splitlines() == [f"planning: {n}/317 plans" for n in (80, 159, 238, 317)]


def test_a_total_learnt_later_is_used():
    bar = progress_bar(0, io.StringIO(), "reach", unit="plan")
    assert isinstance(bar, LineProgress)
    bar.total = 8
    for _ in range(8):
        bar.update(1)
    assert bar.stream.getvalue().splitlines()[-1] == "reach: 8/8 plans"


def test_no_benchmark_or_command_draws_its_own_bar():
    """tqdm is created in foilpath.progress only (a terminal check in one place)."""
    offenders = []
    for p in [*ROOT.joinpath("benchmarks").glob("*.py"),
              *ROOT.joinpath("backend", "foilpath").rglob("*.py")]:
        if p.name == "progress.py":
            continue
        if re.search(r"\btqdm\(", p.read_text()):
            offenders.append(str(p.relative_to(ROOT)))
    assert offenders == [], offenders
