"""A live ``foilpath serve`` in a subprocess: for tests, benchmarks and scripts that talk
to the service over a real socket (the generated clients, the process-restart test, the
browser test, ``make bench-api``, the schemathesis run).

One worker and serial campaigns by default (a predictable service on a shared machine);
no API token (``FOILPATH_API_TOKEN`` is removed from the child's environment).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

__all__ = ["free_port", "start_service", "stop_service", "wait_up"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(port: int, data_dir, *, workers: int | None = 1,
                  extra_env: dict | None = None, extra_args: tuple = (),
                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) -> subprocess.Popen:
    """``python -m foilpath.cli serve --port PORT --data-dir DATA_DIR`` as a subprocess.

    Parameters
    ----------
    port : int
        The port on 127.0.0.1.
    data_dir : str or Path
        The service's store.
    workers : int or None
        ``--workers`` (None: the service's default).
    extra_env : dict or None
        Added to the child's environment (after ``FOILPATH_CAMPAIGN_EXECUTOR=serial`` and
        ``MPLBACKEND=Agg``, which it may override).
    extra_args : tuple
        More ``serve`` arguments.
    stdout, stderr :
        As for :class:`subprocess.Popen` (stderr is read by :func:`wait_up` when the
        service exits early and it is a pipe).
    """
    env = {**os.environ, "FOILPATH_CAMPAIGN_EXECUTOR": "serial", "MPLBACKEND": "Agg",
           **(extra_env or {})}
    env.pop("FOILPATH_API_TOKEN", None)
    cmd = [sys.executable, "-m", "foilpath.cli", "serve", "--port", str(port),
           "--data-dir", str(data_dir)]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    return subprocess.Popen([*cmd, *extra_args], env=env, stdout=stdout, stderr=stderr)


def wait_up(base: str, proc: subprocess.Popen, timeout_s: float = 120.0,
            log_path: str | Path | None = None) -> dict:
    """Poll ``GET {base}/healthz`` until it answers 200; its JSON.

    Raises
    ------
    RuntimeError
        The service exited first (with the tail of its stderr pipe, or of ``log_path``),
        or did not answer within ``timeout_s`` seconds.
    """
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            if log_path is not None:
                tail = Path(log_path).read_text(errors="replace")[-3000:]
            elif proc.stderr is not None:
                tail = proc.stderr.read().decode(errors="replace")[-3000:]
            else:
                tail = ""
            raise RuntimeError(f"the service exited with status {proc.returncode}: {tail}")
        try:
            r = httpx.get(f"{base}/healthz", timeout=1.0)
            if r.status_code == 200:
                return r.json()
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise RuntimeError(f"the service did not answer {base}/healthz within {timeout_s:g} s")


def stop_service(proc: subprocess.Popen, timeout_s: float = 30.0,
                 sig: int = signal.SIGINT) -> None:
    """Stop it with ``sig`` (SIGINT, as Ctrl-C; SIGTERM, as a process manager: both a
    graceful shutdown, SIGTERM's without the interrupt's traceback in the log), killing
    it after ``timeout_s`` seconds."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
