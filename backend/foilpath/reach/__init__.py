"""Hand-off feasibility map ("reach map", issue 12): from which hand-off positions,
headings and altitudes does the terminal planner still find a path to the target?

* :func:`reach_map` — the pure entry point → :class:`ReachResult` (``to_json()``).
* :func:`start_reach` — the same in a background thread (:class:`ReachJob`: progress,
  cancel, wait), for the REST service.
* :func:`plot_reach`, :func:`plot_decision`, :func:`plot_landing` — the PNGs;
  :func:`write_outputs` — reach.json and the PNGs into a folder.

The ``foilpath reach`` subcommand is :func:`foilpath.reach.cli.register`: the top layer,
which nothing in the library imports (an import-linter contract).

Contract: docs/contracts.md, "Reach map"; usage and reading: docs/reach.md.
"""

from .core import (
    MARKED_KINDS,
    NOT_PLANNED,
    OFF_GRID,
    SCHEMA_VERSION,
    UNDER_GROUND,
    FlyResult,
    PlanInputs,
    ReachCell,
    ReachJob,
    ReachResult,
    fly_seed,
    inputs_of,
    plan_cell,
    reach_map,
    start_reach,
)
from .grid import ReachError, ReachGrid, default_grid, even_headings, glide_disc

__all__ = [
    "MARKED_KINDS", "NOT_PLANNED", "OFF_GRID", "SCHEMA_VERSION", "UNDER_GROUND", "FlyResult",
    "PlanInputs", "ReachCell", "ReachError", "ReachGrid", "ReachJob", "ReachResult",
    "default_grid", "even_headings", "fly_seed", "glide_disc", "inputs_of", "plan_cell",
    "plot_decision", "plot_landing", "plot_reach", "reach_map", "start_reach",
    "write_outputs",
]


def __getattr__(name):  # plots load matplotlib only when asked
    if name in ("plot_reach", "plot_decision", "plot_landing"):
        from . import plots
        return getattr(plots, name)
    if name == "write_outputs":
        from .report import write_outputs
        return write_outputs
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
