"""The service as a real process (``foilpath serve``): acknowledged writes survive SIGKILL,
a campaign killed mid-run reads ``interrupted`` after the restart, a taken port is a clear
error, and a 150 MB upload is refused with 413 while it streams.

End-to-end and slower than the route tests (two server starts): marked ``slow``."""

from __future__ import annotations

import signal
import subprocess
import time

import httpx
import pytest
from api_helpers import free_port, start_service, wait_up

pytestmark = pytest.mark.slow


def _start(port: int, data_dir) -> subprocess.Popen:
    return start_service(port, data_dir, stdout=subprocess.PIPE)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    proc.wait(30)


def test_restart_keeps_writes_and_interrupts_campaigns(tmp_path):
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = _start(port, tmp_path)
    try:
        wait_up(base, proc, timeout_s=90.0)
        c = httpx.Client(base_url=base, timeout=60.0)
        nominal = c.get("/v1/samples/paper-nominal").json()
        sc = c.post("/v1/scenarios", json=nominal).json()
        sim = c.post("/v1/simulate?histories=false", json=nominal).json()
        preset = c.get("/v1/campaign-presets/paper-flat").json()
        preset["runs"] = 400
        cid = c.post("/v1/campaigns", json=preset).json()["id"]
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            st = c.get(f"/v1/campaigns/{cid}").json()
            if st["status"] == "running" and st["done"] >= 1:
                break
            time.sleep(0.2)
        assert st["status"] == "running", st

        # a second server on the same port fails with a clear message
        other = _start(port, tmp_path / "other")
        out, err = other.communicate(timeout=60)
        assert other.returncode == 1
        assert b"already in use" in err and str(port).encode() in err

        # 150 MB streamed upload against the default 100 MB limit: 413, nothing stored
        def body():
            chunk = b"\0" * (1 << 20)
            yield (b"--b\r\nContent-Disposition: form-data; name=\"file\"; "
                   b"filename=\"big.tif\"\r\n\r\n")
            for _ in range(150):
                yield chunk
            yield b"\r\n--b--\r\n"

        t0 = time.perf_counter()
        r = c.post("/v1/terrains", content=body(),
                   headers={"content-type": "multipart/form-data; boundary=b"})
        took = time.perf_counter() - t0
        assert r.status_code == 413, r.text
        assert "FOILPATH_MAX_UPLOAD_MB" in r.json()["detail"]
        print(f"150 MB upload refused with 413 in {took:.2f} s")
        assert not list((tmp_path / "terrains").iterdir())
        c.close()
    finally:
        _kill(proc)

    proc = _start(port, tmp_path)
    try:
        wait_up(base, proc, timeout_s=90.0)
        c = httpx.Client(base_url=base, timeout=60.0)
        assert c.get(f"/v1/scenarios/{sc['id']}").json() == nominal
        assert c.get(f"/v1/simulations/{sim['id']}").json() == sim
        st = c.get(f"/v1/campaigns/{cid}").json()
        assert st["status"] == "interrupted" and st["finished"] is not None
        again = c.post(f"/v1/campaigns/{cid}/resubmit")
        assert again.status_code == 202
        assert c.post(f"/v1/campaigns/{again.json()['id']}/cancel").status_code == 200
        c.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            _kill(proc)
