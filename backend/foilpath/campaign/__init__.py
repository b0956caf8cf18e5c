"""Monte Carlo campaigns: dispersions about a base scenario, executors, summaries, plots.

Public API (what the REST service and the CLI call)::

    campaign = load_campaign("paper-flat")            # or parse_campaign(doc)
    job = start_campaign(campaign, LocalExecutor())   # background thread
    job.progress(); job.cancel(); job.wait(); job.summaries()

    result = run_campaign(campaign, executor, guidance="baseline")   # blocking
    summary = summarize(result); write_report([result], out_dir)

    scenario = make_run_scenario(campaign, k)         # re-fly run k alone
"""

from .dispersions import make_run_scenario, run_seed_sequence, simulation_seed
from .executors import DaskExecutor, LocalExecutor, SerialExecutor, make_executor
from .jobs import CampaignJob, start_campaign
from .montecarlo import CampaignResult, RunRecord, fly_run, run_campaign
from .presets import preset_names
from .report import write_report
from .spec import Campaign, CampaignError, load_campaign, parse_campaign
from .stats import percentile
from .summary import CampaignSummary, cep, summarize

__all__ = [
    "Campaign", "CampaignError", "CampaignJob", "CampaignResult", "CampaignSummary",
    "DaskExecutor", "LocalExecutor", "RunRecord", "SerialExecutor", "cep", "fly_run",
    "load_campaign", "make_executor", "make_run_scenario", "parse_campaign", "percentile",
    "preset_names", "run_campaign", "run_seed_sequence", "simulation_seed", "start_campaign",
    "summarize", "write_report",
]
