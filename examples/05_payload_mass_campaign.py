"""A campaign that disperses the payload weight of a cargo system (issue 31).

``cargo-payload.campaign.json`` flies the sample ``paper-nominal-cargo``'s vehicle (a
JPADS 2K-class system given by its figures) with the all-up mass
drawn per run from 600 to 1000 kg; the planner and the MPC keep the parameters identified
once from the nominal figures (docs/vehicle.md §6.5).

Run: ``.venv/bin/python examples/05_payload_mass_campaign.py``
"""

from pathlib import Path

from foilpath.campaign.executors import SerialExecutor
from foilpath.campaign.montecarlo import run_campaign
from foilpath.campaign.spec import load_campaign
from foilpath.campaign.summary import summarize

CAMPAIGN = Path(__file__).resolve().parent / "cargo-payload.campaign.json"


def main(runs: int = 10):
    campaign = load_campaign(CAMPAIGN)
    result = run_campaign(campaign, SerialExecutor(), indices=range(runs))
    s = summarize(result)
    print(f"{s.ok_runs} runs of {campaign.name}: CEP50 {s.cep50_m:.1f} m, "
          f"CEP90 {s.cep90_m:.1f} m")
    return s


if __name__ == "__main__":
    main()
