"""One poller for every job of the service a tab follows (campaigns, reach maps, and
release maps later): start, poll until it finishes, cancel.  Each tab supplies what it
shows; the polling loop is written once."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from .client import ApiError, CampaignStatus


@dataclass
class JobControls:
    """The GUI a job drives: its start and cancel buttons, its progress bar and the
    markdown line that says what it is doing."""

    start_btn: object
    cancel_btn: object
    progress: object
    text: object


class JobPoller:
    """Follows one job at a time for one tab.

    Parameters
    ----------
    title : str
        "Campaign", "Reach map" (the status line and notifications).
    controls : JobControls
    fetch : callable(id) -> CampaignStatus
        ``GET`` of the job's status.
    cancel : callable(id) -> CampaignStatus
        ``POST .../cancel``.
    on_finished : callable(status)
        Called (in the poller's thread) with the final status.
    notify : callable(title, body, error)
    poll_s : float
    closed : threading.Event
        The tab's; polling stops when it is set.
    """

    def __init__(self, title: str, controls: JobControls, fetch: Callable, cancel: Callable,
                 on_finished: Callable, notify: Callable, poll_s: float,
                 closed: threading.Event):
        self.title, self.c = title, controls
        self._fetch, self._cancel, self._finished = fetch, cancel, on_finished
        self._notify, self.poll_s, self.closed = notify, poll_s, closed
        self.status: CampaignStatus | None = None

    def follow(self, st: CampaignStatus) -> None:
        """A job has started: set the controls and poll it in the background."""
        self.status = st
        self.c.start_btn.disabled = True
        self.c.cancel_btn.disabled = False
        self.c.progress.value = 0.0
        self.c.progress.animated = True
        self.c.text.content = f"{self.title} **{st.id}** {st.status}…"
        threading.Thread(target=self._poll, args=(st.id,), daemon=True,
                         name=f"poll-{st.id}").start()

    def cancel(self) -> None:
        if self.status is None:
            return
        st = self._cancel(self.status.id)
        self.c.text.content = f"{self.title} **{st.id}**: cancel requested ({st.status})."

    def _poll(self, job_id: str) -> None:
        st = None
        while not self.closed.is_set():
            try:
                st = self._fetch(job_id)
            except ApiError as exc:
                self._notify(self.title, exc.reason, True)
                break
            self.status = st
            self.c.progress.value = 100.0 * st.fraction
            self.c.text.content = (f"{self.title} **{job_id}** {st.status}: {st.done} / "
                                   f"{st.total}")
            if st.finished:
                break
            time.sleep(self.poll_s)
        self.c.start_btn.disabled = False
        self.c.cancel_btn.disabled = True
        self.c.progress.animated = False
        if st is not None and st.finished:
            self._finished(st)
