"""A full schemathesis run of the REST service (issue 35, "Done when"): ``st run`` against
a live ``foilpath serve``.

Starts ``foilpath serve`` on a free loopback port (temporary data directory, one worker,
serial campaigns) with the small service limits of the suite's schemathesis test
(``tests/api/test_schemathesis.py``), so that generated scenarios are cheap to plan and fly,
then runs the schemathesis CLI on its ``/openapi.json`` with every check and every phase
(examples, coverage, fuzzing, stateful) and prints its summary.  ``positive_data_acceptance``
also accepts 401/403/404/409/422: a schema-valid request can still fail a check JSON
Schema cannot state (docs/api.md, "Scenario files over the service").

The hooks of ``tests/api/fuzz_hooks.py`` give the terrain upload real DEM files (JSON
Schema cannot describe one).

Usage::

    python benchmarks/fuzz_api.py [--max-examples 30] [--workers 1] [--seed 20141013]
                                  [--phases examples,coverage,fuzzing,stateful]
                                  [--report-dir DIR] [-- more st run options]

The command and its result counts are recorded in docs/api.md ("Fuzzing").
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from foilpath_api.live import free_port, start_service, stop_service, wait_up

LIMITS = {"FOILPATH_MAX_SIM_TIME_S": "60", "FOILPATH_MIN_DT_S": "0.02",
          "FOILPATH_MAX_MPC_HORIZON_S": "3", "FOILPATH_MAX_TOTAL_TIME_CAP_S": "0.2",
          "FOILPATH_MAX_TOTAL_EVALS": "500", "FOILPATH_MAX_CAMPAIGN_RUNS": "2",
          "FOILPATH_MAX_REACH_PLANS": "16", "FOILPATH_MAX_REACH_FLY": "0",
          "FOILPATH_PLAN_TIMEOUT_S": "20", "FOILPATH_SIMULATE_TIMEOUT_S": "30",
          "FOILPATH_MAX_UPLOAD_MB": "1", "FOILPATH_MAX_RELEASE_CELLS": "50",
          "FOILPATH_MAX_RELEASE_FLY": "0"}
"""The suite's schemathesis limits (``tests/api/test_schemathesis.py``)."""

CONFIG = """\
[checks.positive_data_acceptance]
expected-statuses = ["2xx", "401", "403", "404", "409", "422"]
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-examples", type=int, default=30)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=20141013)
    ap.add_argument("--phases", default="examples,coverage,fuzzing,stateful")
    ap.add_argument("--report-dir", default=None)
    ap.add_argument("--request-timeout", type=float, default=60.0)
    ap.add_argument("st_args", nargs="*", help="more `st run` options (after --)")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="foilpath-fuzz-"))
    port = free_port()
    env = {**os.environ, "FOILPATH_CAMPAIGN_EXECUTOR": "serial", "MPLBACKEND": "Agg",
           **LIMITS}
    env.pop("FOILPATH_API_TOKEN", None)
    log = open(tmp / "serve.log", "wb")  # noqa: SIM115 - closed below
    proc = start_service(port, tmp / "data", extra_env=LIMITS, stdout=log,
                         stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        try:
            wait_up(base, proc, timeout_s=180.0, log_path=tmp / "serve.log")
        except RuntimeError as exc:
            raise SystemExit(str(exc)) from None
        cfg = tmp / "schemathesis.toml"
        cfg.write_text(CONFIG)
        st = Path(sys.executable).with_name("st")
        report_dir = args.report_dir or str(tmp / "report")
        cmd = [str(st), "--config-file", str(cfg), "run", f"{base}/openapi.json",
               "--checks", "all", "--max-examples", str(args.max_examples),
               "--workers", str(args.workers), "--seed", str(args.seed),
               "--phases", args.phases, "--request-timeout", str(args.request_timeout),
               "--suppress-health-check", "all", "--no-color",
               "--report", "ndjson", "--report-dir", report_dir, *args.st_args]
        print("$", " ".join(cmd), flush=True)
        t0 = time.monotonic()
        here = str(Path(__file__).resolve().parents[1] / "tests" / "api")  # fuzz_hooks
        st_env = {**env, "SCHEMATHESIS_HOOKS": "fuzz_hooks",
                  "PYTHONPATH": os.pathsep.join([here, env.get("PYTHONPATH", "")])}
        rc = subprocess.call(cmd, env=st_env, cwd=tmp)  # its .schemathesis cache there
        print(f"schemathesis exit status {rc}, {time.monotonic() - t0:.0f} s; "
              f"report in {report_dir}", flush=True)
        return rc
    finally:
        stop_service(proc, sig=signal.SIGTERM)
        log.close()
        text = (tmp / "serve.log").read_text(errors="replace")
        errors = [ln for ln in text.splitlines() if "Traceback" in ln or " 500 " in ln
                  or "refused by the core" in ln or "Error" in ln]
        print(f"server log: {len(text.splitlines())} lines, {len(errors)} error lines",
              flush=True)
        for ln in errors[:40]:
            print("  ", ln[:300])
        if args.report_dir is None:
            keep = Path(tempfile.gettempdir()) / "foilpath-fuzz-last"
            shutil.rmtree(keep, ignore_errors=True)
            shutil.copytree(tmp, keep, ignore=shutil.ignore_patterns("data"))
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
