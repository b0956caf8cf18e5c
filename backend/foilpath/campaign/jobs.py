"""A campaign flying in a background thread, for the REST service.

:func:`start_campaign` flies :func:`~foilpath.campaign.montecarlo.run_campaign` for each
guidance method in a thread; its :class:`CampaignJob` reports progress, can be cancelled
and waited for (:class:`~foilpath.campaign.executors.ThreadedJob`), and gives the summary
of each finished method (:mod:`.summary`).  Above both :mod:`.montecarlo` and
:mod:`.summary`: neither imports it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from .executors import Executor, LocalExecutor, ThreadedJob, error_text
from .montecarlo import METHODS, Progress, run_campaign
from .spec import Campaign
from .summary import summarize


@dataclass
class CampaignJob(ThreadedJob):
    """A campaign flying in a background thread (what the REST service holds per job).

    ``status`` is one of "running", "done", "cancelled", "failed"; ``results`` maps each
    guidance method to its :class:`CampaignResult` as it completes; ``error`` holds the
    text of an unexpected failure of the driver itself (run failures are records).
    """

    campaign: Campaign
    methods: tuple
    status: str = "running"
    results: dict = field(default_factory=dict)
    error: str | None = None
    _done: int = 0
    _total: int = 0
    _cancel: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def summaries(self) -> dict:
        """Summary JSON per finished method (foilpath.campaign.summary)."""
        return {m: summarize(r).to_json() for m, r in self.results.items()}


def start_campaign(campaign: Campaign, executor: Executor | None = None, *,
                   methods: Sequence[str] | None = None, simulate: Callable | None = None,
                   on_progress: Progress | None = None) -> CampaignJob:
    """Start flying ``campaign`` in a background thread and return its job at once.

    Parameters
    ----------
    campaign : Campaign
    executor : Executor, optional
        Default: a local process pool on every core; kept open across the methods.
    methods : sequence of {"bezier", "baseline"}, optional
        Guidance methods flown one after the other on the same draws; default the
        campaign's own.
    simulate : callable, optional
        As in :func:`run_campaign`.
    on_progress : callable, optional
        Also called with (done, total) over all methods.

    Returns
    -------
    CampaignJob
    """
    meths = tuple(methods) if methods else (campaign.method,)
    for m in meths:
        if m not in METHODS:
            raise ValueError(f"guidance method must be one of {METHODS}, got {m!r}")
    job = CampaignJob(campaign, meths)
    job._total = campaign.runs * len(meths)
    ex = executor if executor is not None else LocalExecutor()

    def body() -> None:
        try:
            with ex:
                for j, m in enumerate(meths):
                    def prog(done: int, total: int, j=j) -> None:
                        with job._lock:
                            job._done = j * campaign.runs + done
                        if on_progress is not None:
                            on_progress(job._done, job._total)
                    res = run_campaign(campaign, ex, guidance=m, simulate=simulate,
                                       progress=prog, cancel=job._cancel)
                    job.results[m] = res
                    if res.cancelled:
                        break
            job.status = "cancelled" if job._cancel.is_set() else "done"
        except Exception as exc:
            job.error = error_text(exc)
            job.status = "failed"

    job._thread = threading.Thread(target=body, name=f"campaign-{campaign.name}", daemon=True)
    job._thread.start()
    return job
