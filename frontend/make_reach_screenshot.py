"""Take the README's reach-layer screenshot (docs/img/viewer-reach.png).

Like ``make_screenshots.py`` (whose helpers it uses): starts the service and the viewer on
free ports, drives headless Debian chromium (``/usr/bin/chromium``) on the built-in Waimea
Canyon drop, runs the Reach tab's default map (21 × 21 positions × 4 headings) and saves
the picture.

``.venv/bin/python frontend/make_reach_screenshot.py [--out docs/img]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from make_screenshots import _wait, shoot, viewer_page


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with viewer_page() as (page, s):
        page.get_by_role("tab", name="Reach", exact=True).first.click()
        t0 = time.monotonic()
        page.get_by_role("button", name="Run reach map", exact=True).click()
        _wait(lambda: s.completed["reach"] == 1, 900, "the reach map")
        print(f"reach map {s.reach_tab.reach_job.id}: {s.reach_tab.reach_job.status}, "
              f"{time.monotonic() - t0:.1f} s in the viewer")
        shoot(page, out / "viewer-reach.png", 2500)
    print(f"wrote {out}/viewer-reach.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
