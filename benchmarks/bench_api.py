"""`make bench-api`: load on the REST service's ``POST /v1/plan`` (issue 9, "Load").

Starts a real ``foilpath serve`` on a free loopback port (temporary data directory, the
default worker count), then drives it with a small asyncio + httpx load generator using
the planner benchmark's paper-like hand-off states (``benchmarks/corpus.py``) as
scenario files:

1. 16 concurrent clients for 30 s (below saturation): throughput, p50/p99 latency, errors.
2. 128 clients for 15 s (past saturation): only 200s and fast 503s with ``Retry-After``.
3. 16 clients for 10 s again: recovery.

Target on the 2-core machine: >= 100 plans/s at p99 <= 250 ms, zero errors below
saturation.  The load generator shares the machine with the server (and anything else
running), so the figures are a lower bound of what the service does alone.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import math
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from corpus import paper_like  # noqa: E402
from foilpath.scenario import reference_kinematics  # noqa: E402
from foilpath_api.live import free_port, start_service, stop_service, wait_up  # noqa: E402


def scenario_bodies(n: int) -> list[bytes]:
    """Scenario files of ``n`` paper-like states (wind as speed and meteorological
    direction: the corpus gives the air's velocity vector)."""
    out = []
    for k, (_, st, w) in enumerate(paper_like(n, reference_kinematics())):
        speed = math.hypot(w[0], w[1])
        to_deg = math.degrees(math.atan2(w[1], w[0]))
        doc = {"schema_version": 1, "name": f"paper-like-{k}",
               "handoff": {"north_m": st.north_m, "east_m": st.east_m,
                           "altitude_m": st.altitude_m,
                           "heading_deg": math.degrees(st.heading_rad) % 360.0},
               "wind": {"speed_mps": speed, "from_deg": (to_deg + 180.0) % 360.0}}
        out.append(json.dumps(doc).encode())
    return out


def _cpu_s(pid: int) -> float:
    """CPU time (user + system, s) of a process, from /proc (Linux)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def cpu_split(pid: int) -> tuple[float, float]:
    """(server process CPU s, worker processes CPU s) so far."""
    return _cpu_s(pid), sum(_cpu_s(c) for c in _children(pid))


class Tally:
    """Latencies (s) per status code, and which 503s carried Retry-After."""

    def __init__(self):
        self.lat = collections.defaultdict(list)
        self.retry_after = 0
        self.errors = collections.Counter()
        self.client_cpu_s = 0.0

    def statuses(self) -> dict:
        return {k: len(v) for k, v in sorted(self.lat.items())}


async def drive(base: str, bodies: list[bytes], clients: int, duration_s: float,
                backoff: str | None = None) -> Tally:
    """``clients`` concurrent loops posting plans for ``duration_s``; after a 503 a client
    waits the ``Retry-After`` seconds when ``backoff == "retry-after"``, else 50 ms."""
    tally = Tally()
    stop = time.perf_counter() + duration_s
    limits = httpx.Limits(max_connections=1, max_keepalive_connections=1)
    headers = {"content-type": "application/json"}
    cpu0 = time.process_time()

    async def one(ci: int) -> None:
        # one connection per client (a shared pool of many connections costs the load
        # generator more CPU than the server spends per request)
        async with httpx.AsyncClient(base_url=base, limits=limits, timeout=60.0) as client:
            k = ci
            while time.perf_counter() < stop:
                body = bodies[k % len(bodies)]
                k += clients
                t0 = time.perf_counter()
                try:
                    r = await client.post("/v1/plan", content=body, headers=headers)
                except httpx.HTTPError as exc:
                    tally.errors[type(exc).__name__] += 1
                    continue
                dt = time.perf_counter() - t0
                tally.lat[r.status_code].append(dt)
                if r.status_code == 503:
                    wait = 0.05
                    if r.headers.get("retry-after"):
                        tally.retry_after += 1
                        if backoff == "retry-after":
                            wait = float(r.headers["retry-after"])
                    await asyncio.sleep(min(wait, max(0.0, stop - time.perf_counter())))

    await asyncio.gather(*(one(i) for i in range(clients)))
    tally.client_cpu_s = time.process_time() - cpu0
    return tally


def report(title: str, t: Tally, duration_s: float, cpu: tuple | None = None) -> None:
    ok = np.array(t.lat.get(200, [])) * 1e3
    n_ok = ok.size
    other = {k: len(v) for k, v in t.lat.items() if k != 200}
    print(f"\n{title}")
    print(f"  plans/s {n_ok / duration_s:7.1f}   (200s: {n_ok} in {duration_s:.0f} s)")
    if n_ok:
        print(f"  latency of 200s: p50 {np.percentile(ok, 50):6.1f} ms   "
              f"p99 {np.percentile(ok, 99):6.1f} ms   max {ok.max():6.1f} ms")
    busy = np.array(t.lat.get(503, [])) * 1e3
    if busy.size:
        print(f"  503s: {busy.size} ({t.retry_after} with Retry-After)   latency p50 "
              f"{np.percentile(busy, 50):.1f} ms   p99 {np.percentile(busy, 99):.1f} ms")
    if cpu is not None and n_ok:
        n_all = sum(len(v) for v in t.lat.values())
        print(f"  CPU: server process {cpu[0] * 1e3 / n_all:.2f} ms per response, workers "
              f"{cpu[1] * 1e3 / n_ok:.2f} ms per plan, load generator "
              f"{t.client_cpu_s * 1e3 / n_all:.2f} ms per response")
    print(f"  status codes {t.statuses()}   non-200/503 responses "
          f"{sum(v for k, v in other.items() if k != 503)}   transport errors "
          f"{sum(t.errors.values())} {dict(t.errors) if t.errors else ''}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="phase 1 length, s")
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--overload-clients", type=int, default=128)
    args = ap.parse_args()
    bodies = scenario_bodies(300)
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix="foilpath-bench-api-") as data:
        proc = start_service(port, data, workers=None)  # the service's own worker count
        try:
            health = wait_up(base, proc)
            print(f"bench-api: foilpath serve on {base}, {health['workers']} worker processes, "
                  f"{len(bodies)} paper-like scenario bodies; machine: {os.cpu_count()} CPUs, "
                  f"load average {os.getloadavg()[0]:.1f} at start (shared machine: the load "
                  "generator and other jobs compete with the server)")
            asyncio.run(drive(base, bodies, 4, 2.0))  # warm the connection path
            d1, d2, d3 = args.duration, args.duration / 2, args.duration / 3
            def phase(clients, duration, backoff):
                c0 = cpu_split(proc.pid)
                t = asyncio.run(drive(base, bodies, clients, duration, backoff))
                c1 = cpu_split(proc.pid)
                return t, (c1[0] - c0[0], c1[1] - c0[1])

            t1, c1 = phase(args.clients, d1, None)
            report(f"1. {args.clients} clients, {d1:.0f} s (below saturation)", t1, d1, c1)
            t2, c2 = phase(args.overload_clients, d2, "retry-after")
            report(f"2. {args.overload_clients} clients, {d2:.0f} s (past saturation; "
                   "a client waits Retry-After after a 503)", t2, d2, c2)
            t3, c3 = phase(args.clients, d3, None)
            report(f"3. {args.clients} clients, {d3:.0f} s (recovery)", t3, d3, c3)
            ok1 = np.array(t1.lat.get(200, [])) * 1e3
            errs1 = sum(len(v) for k, v in t1.lat.items() if k != 200) + sum(t1.errors.values())
            bad2 = sum(len(v) for k, v in t2.lat.items() if k not in (200, 503)) + \
                sum(t2.errors.values())
            print("\ntargets: >= 100 plans/s at p99 <= 250 ms, zero errors below saturation; "
                  "past it only 200s and 503s with Retry-After")
            print(f"  below saturation: {ok1.size / d1:.1f} plans/s, p99 "
                  f"{np.percentile(ok1, 99) if ok1.size else float('nan'):.1f} ms, "
                  f"{errs1} errors")
            print(f"  past saturation: {bad2} responses other than 200/503, "
                  f"{len(t2.lat.get(503, [])) - t2.retry_after} 503s without Retry-After")
            print(f"  load average {os.getloadavg()[0]:.1f} at the end")
        finally:
            stop_service(proc, sig=signal.SIGTERM)


if __name__ == "__main__":
    main()
