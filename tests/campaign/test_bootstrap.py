"""Bootstrap confidence intervals of CEP50 / CEP90 against answers found another way.

Independent answers: the Rayleigh distribution's quantiles (σ √(−2 ln(1 − p)): the CEP of
a circular normal impact cloud), the distribution-free order-statistic interval of a
quantile (the number of sample points under the true quantile is Binomial(n, p); David &
Nagaraja, *Order Statistics*, 3rd ed., §7.1), and the asymptotic standard error of a
sample quantile √(p (1 − p) / n) / f(q_p) (same, §10.2), which makes the width shrink as
1 / √n.
"""

import json
import math

import numpy as np
import pytest
from scipy import stats

from foilpath.campaign.montecarlo import CampaignResult, RunRecord
from foilpath.campaign.spec import parse_campaign
from foilpath.campaign.summary import (
    BOOTSTRAP_TAG,
    bootstrap_percentile_intervals,
    cep_interval,
    format_table,
    summarize,
)

CAMPAIGN = parse_campaign({"name": "boot", "runs": 3, "seed": 77, "base": {
    "target": {"north_m": 0.0, "east_m": 0.0},
    "handoff": {"north_m": 0.0, "east_m": 0.0, "altitude_m": 100.0, "heading_deg": 0.0}}})


def _rayleigh_q(p: float, sigma: float = 1.0) -> float:
    return sigma * math.sqrt(-2.0 * math.log(1.0 - p))


def _rayleigh_pdf(x: float, sigma: float = 1.0) -> float:
    return x / sigma**2 * math.exp(-x * x / (2.0 * sigma**2))


def _misses(n: int, seed: int) -> np.ndarray:
    """Horizontal misses of a circular normal impact cloud, σ = 1 m: Rayleigh(1)."""
    xy = np.random.default_rng(seed).normal(0.0, 1.0, (n, 2))
    return np.hypot(xy[:, 0], xy[:, 1])


def test_interval_covers_the_rayleigh_quantiles_in_about_95_percent_of_samples():
    # 200 independent campaigns of 200 runs: the 95 % interval should cover the true CEP
    # in about 95 % of them (binomial s.d. 1.5 %)
    q50, q90 = _rayleigh_q(0.5), _rayleigh_q(0.9)
    rng = np.random.default_rng(np.random.SeedSequence([11, 1]))
    hits = np.zeros(2)
    for k in range(200):
        ci = bootstrap_percentile_intervals(_misses(200, 1000 + k), (50.0, 90.0), rng,
                                            resamples=400)
        hits += [ci[0, 0] <= q50 <= ci[0, 1], ci[1, 0] <= q90 <= ci[1, 1]]
    cover = hits / 200
    assert np.all(cover >= 0.88) and np.all(cover <= 0.995), cover


@pytest.mark.parametrize("p", [50.0, 90.0])
def test_ends_match_the_order_statistic_interval(p):
    # distribution-free: #(r_i < q_p) ~ Binomial(n, p), so [r_(l), r_(u)] with l, u the
    # 2.5 % / 97.5 % binomial quantiles is an (at least) 95 % interval; the bootstrap ends
    # should sit within a few order statistics of it (rank s.d. √(n p (1 − p)) ≈ 16 / 9.5)
    n = 1000
    r = np.sort(_misses(n, 5))
    ci = bootstrap_percentile_intervals(r, (p,), np.random.default_rng(3), resamples=4000)
    lo_rank = int(stats.binom.ppf(0.025, n, p / 100.0))
    hi_rank = int(stats.binom.ppf(0.975, n, p / 100.0))
    rank_lo = int(np.searchsorted(r, ci[0, 0]))
    rank_hi = int(np.searchsorted(r, ci[0, 1]))
    sd = math.sqrt(n * p / 100.0 * (1.0 - p / 100.0))
    assert abs(rank_lo - lo_rank) <= 0.3 * sd + 1, (rank_lo, lo_rank)
    assert abs(rank_hi - hi_rank) <= 0.3 * sd + 1, (rank_hi, hi_rank)


def test_width_matches_the_asymptotic_standard_error_and_shrinks_as_one_over_root_n():
    widths = {}
    for n in (400, 6400):
        ci = bootstrap_percentile_intervals(_misses(n, n), (50.0, 90.0),
                                            np.random.default_rng(n), resamples=2000)
        widths[n] = ci[:, 1] - ci[:, 0]
        for j, p in enumerate((0.5, 0.9)):
            se = math.sqrt(p * (1.0 - p) / n) / _rayleigh_pdf(_rayleigh_q(p))
            assert widths[n][j] == pytest.approx(2.0 * 1.96 * se, rel=0.25), (n, p)
    ratio = widths[400] / widths[6400]  # √16 = 4
    assert np.all((ratio > 3.0) & (ratio < 5.3)), ratio


def _records(miss_list):
    return tuple(RunRecord(index=k, seed=k, guidance="bezier", impact_north_m=m,
                           impact_east_m=0.0, miss_m=m, wind_speed_mps=2.0, wind_from_deg=0.0)
                 for k, m in enumerate(miss_list))


def _result(recs, campaign=CAMPAIGN):
    return CampaignResult(campaign, "bezier", tuple(recs), len(recs), False, 1.0, "serial", 1)


def test_same_campaign_same_interval_bit_for_bit_and_the_seed_matters():
    miss = _misses(150, 9)
    recs = _records(miss)
    a, b = summarize(_result(recs)), summarize(_result(recs))
    assert a.cep50_ci95_m == b.cep50_ci95_m and a.cep90_ci95_m == b.cep90_ci95_m
    assert a.to_json()["cep50_ci95_m"] == b.to_json()["cep50_ci95_m"]
    # the stream is SeedSequence([master seed, tag]), nothing else
    direct = bootstrap_percentile_intervals(
        miss, (50.0, 90.0), np.random.default_rng(np.random.SeedSequence([77, BOOTSTRAP_TAG])))
    assert a.cep50_ci95_m == tuple(direct[0]) and a.cep90_ci95_m == tuple(direct[1])
    other = summarize(_result(recs, CAMPAIGN.with_overrides(seed=78)))
    assert other.cep50_ci95_m != a.cep50_ci95_m
    lo, hi = a.cep50_ci95_m
    assert lo < a.cep50_m < hi and a.cep90_ci95_m[0] < a.cep90_m < a.cep90_ci95_m[1]
    j = a.to_json()
    assert j["cep_interval"]["resamples"] == 2000 and j["cep_interval"]["level"] == 0.95
    assert j["cep_interval"]["seed"] == [77, BOOTSTRAP_TAG]


def test_large_sample_is_drawn_in_blocks_with_the_same_answer_as_a_fresh_generator():
    # n = 5000: 4e6 / n = 800 resamples per block, so three blocks for B = 2000
    miss = _misses(5000, 1)
    a = cep_interval(miss, 5)
    b = cep_interval(miss, 5)
    assert a == b and a.cep50_m[0] < _rayleigh_q(0.5) < a.cep50_m[1]


@pytest.mark.parametrize("n", [0, 1])
def test_empty_or_one_run_gives_nan_not_an_exception(n):
    s = summarize(_result(_records([3.0] * n)))
    assert all(math.isnan(v) for v in s.cep50_ci95_m + s.cep90_ci95_m)
    j = s.to_json()
    json.dumps(j, allow_nan=False)
    assert j["cep50_ci95_m"] == [None, None] and j["cep90_ci95_m"] == [None, None]
    table = format_table([s])
    assert "CEP50 95 % CI (bootstrap)" in table and "n/a" in table


def test_two_runs_give_a_finite_interval_within_the_sample():
    ci = cep_interval([1.0, 4.0], 1)
    assert 1.0 <= ci.cep50_m[0] <= ci.cep50_m[1] <= 4.0
    assert ci.cep50_m[0] < ci.cep50_m[1]


def test_bad_arguments_are_named():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="resamples"):
        bootstrap_percentile_intervals([1.0, 2.0], (50.0,), rng, resamples=0)
    with pytest.raises(ValueError, match="level"):
        bootstrap_percentile_intervals([1.0, 2.0], (50.0,), rng, level=1.0)
    with pytest.raises(ValueError, match="percentiles"):
        bootstrap_percentile_intervals([1.0, 2.0], (120.0,), rng)


def test_table_prints_the_interval():
    s = summarize(_result(_records(_misses(60, 2))))
    lo, hi = s.cep50_ci95_m
    assert f"{lo:.1f} - {hi:.1f} m" in format_table([s])
