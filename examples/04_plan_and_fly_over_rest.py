"""Plan and fly a drop over the REST service with the Python client (``foilpath_client``).

Start a service first (``.venv/bin/foilpath serve``), then run:
``.venv/bin/python examples/04_plan_and_fly_over_rest.py [http://127.0.0.1:8000]``

The client needs only httpx: this script imports nothing of the foilpath core.
"""

import sys

from foilpath_client import FoilpathClient


def main(base_url: str = "http://127.0.0.1:8000"):
    with FoilpathClient(base_url) as fp:
        scenario = fp.sample("paper-nominal")  # a scenario file, as a dict
        scenario["wind"]["speed_mps"] = 3.0
        plan = fp.plan(scenario)
        print(f"plan: {plan['kind']} with {plan['n_curves']} curve(s), predicted miss "
              f"{plan['predicted_miss_m']:.2f} m, solved in {plan['solve_time_s']:.2f} s")
        flight = fp.simulate(scenario, histories=False)
        print(f"flight {flight['id']}: landed {flight['miss_distance_m']:.1f} m from the "
              f"target after {flight['flight_time_s']:.0f} s, {len(flight['plans'])} plan(s)")
        return plan, flight


if __name__ == "__main__":
    main(*sys.argv[1:2])
