"""Executors: identical records on every executor, progress, cancel, failures recorded.

These use the picklable stand-in simulators of ``campaign_fakes`` (deterministic in the
run's seed, like the real one); tests/campaign/test_campaign_e2e.py repeats the
reproducibility check with the closed-loop simulator.
"""

import threading

import pytest
from campaign_fakes import crashing_simulate, failing_simulate, fake_simulate, slow_simulate

from foilpath.campaign.dispersions import simulation_seed
from foilpath.campaign.executors import (
    DaskExecutor,
    LocalExecutor,
    SerialExecutor,
    make_executor,
)
from foilpath.campaign.jobs import start_campaign
from foilpath.campaign.montecarlo import fly_run, run_campaign
from foilpath.campaign.spec import load_campaign

CAMPAIGN = load_campaign("paper-flat").with_overrides(runs=14)


def _view(result):
    return [r.to_json(timings=False) for r in result.records]


@pytest.fixture(scope="module")
def serial_result():
    return run_campaign(CAMPAIGN, SerialExecutor(), simulate=fake_simulate)


def test_serial_records_are_sorted_and_complete(serial_result):
    assert [r.index for r in serial_result.records] == list(range(14))
    assert all(r.ok for r in serial_result.records) and not serial_result.cancelled
    assert {r.seed for r in serial_result.records} == {simulation_seed(CAMPAIGN.seed, k)
                                                       for k in range(14)}


def test_local_pool_one_and_two_workers_match_serial(serial_result):
    one = run_campaign(CAMPAIGN, LocalExecutor(1, warmup=False), simulate=fake_simulate)
    two = run_campaign(CAMPAIGN, LocalExecutor(2, context="forkserver", warmup=False),
                       simulate=fake_simulate)
    assert _view(one) == _view(serial_result) == _view(two)
    assert two.workers == 2 and "local" in two.executor


def test_dask_local_cluster_matches_serial(serial_result):
    res = run_campaign(CAMPAIGN, DaskExecutor(workers=2, warmup=False), simulate=fake_simulate)
    assert _view(res) == _view(serial_result)
    assert res.executor.startswith("dask LocalCluster")


def test_one_run_reflown_alone_matches_its_record(serial_result):
    for k in (0, 9):
        assert fly_run(CAMPAIGN, k, simulate=fake_simulate).to_json(timings=False) == \
            serial_result.records[k].to_json(timings=False)
    sub = run_campaign(CAMPAIGN, SerialExecutor(), indices=[11, 3], simulate=fake_simulate)
    assert [r.index for r in sub.records] == [3, 11]
    assert _view(sub) == [_view(serial_result)[3], _view(serial_result)[11]]


def test_progress_reports_every_run():
    seen = []
    run_campaign(CAMPAIGN, LocalExecutor(2, warmup=False), simulate=fake_simulate,
                 progress=lambda done, total: seen.append((done, total)))
    assert seen == [(i, 14) for i in range(1, 15)]


def test_failed_runs_are_recorded_with_error_and_seed():
    res = run_campaign(CAMPAIGN, LocalExecutor(2, warmup=False), simulate=failing_simulate)
    assert len(res.records) == 14
    bad = [r for r in res.records if not r.ok]
    expect = [k for k in range(14) if simulation_seed(CAMPAIGN.seed, k) % 3 == 0]
    assert [r.index for r in bad] == expect and expect
    for r in bad:
        assert r.error.startswith("RuntimeError: synthetic failure for seed")
        assert r.seed == simulation_seed(CAMPAIGN.seed, r.index)
        assert r.handoff_altitude_m == pytest.approx(152.4)  # the draws are kept


def test_a_dead_worker_becomes_failed_records_not_a_crash():
    res = run_campaign(CAMPAIGN.with_overrides(runs=6), LocalExecutor(2, warmup=False),
                       simulate=crashing_simulate)
    assert [r.index for r in res.records] == list(range(6))
    broken = [r for r in res.records if not r.ok]
    assert broken and all("BrokenProcessPool" in r.error for r in broken)
    assert 1 in {r.index for r in broken}


@pytest.mark.parametrize("executor", [SerialExecutor(), LocalExecutor(2, warmup=False)],
                         ids=["serial", "local"])
def test_cancel_stops_submitting_and_keeps_finished_runs(executor):
    cancel = threading.Event()

    def progress(done, total):
        if done >= 2:
            cancel.set()

    c = CAMPAIGN.with_overrides(runs=40)
    res = run_campaign(c, executor, simulate=slow_simulate, progress=progress, cancel=cancel)
    assert res.cancelled and 2 <= len(res.records) < 12
    idx = [r.index for r in res.records]
    assert idx == sorted(idx) and all(r.ok for r in res.records)


def test_background_job_progress_and_cancel():
    job = start_campaign(CAMPAIGN, SerialExecutor(), methods=["bezier", "baseline"],
                         simulate=fake_simulate)
    assert job.wait(60) and job.status == "done" and job.error is None
    assert job.progress() == (28, 28)
    sums = job.summaries()
    assert set(sums) == {"bezier", "baseline"} and sums["baseline"]["runs"] == 14
    slow = start_campaign(CAMPAIGN.with_overrides(runs=50), SerialExecutor(),
                          simulate=slow_simulate)
    slow.cancel()
    assert slow.wait(30) and slow.status == "cancelled"
    done, total = slow.progress()
    assert total == 50 and done < 5
    with pytest.raises(ValueError):
        start_campaign(CAMPAIGN, SerialExecutor(), methods=["spiral"])


def test_make_executor():
    assert isinstance(make_executor("serial"), SerialExecutor)
    assert make_executor("local", 3).workers == 3
    assert isinstance(make_executor("local", scheduler="tcp://127.0.0.1:1"), DaskExecutor)
    with pytest.raises(ValueError):
        make_executor("cluster")
    with pytest.raises(ValueError):
        LocalExecutor(2, context="fork")
