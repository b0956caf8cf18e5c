"""The README is the user's first page: it must list every setting the service reads and
every ``make bench-*`` target the Makefile has (issue 9: "settings ... all listed in the
README")."""

from __future__ import annotations

import re
from pathlib import Path

from foilpath_api.settings import Settings

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")


def test_readme_lists_every_service_setting():
    missing = [f"FOILPATH_{name.upper()}" for name in Settings.model_fields
               if f"`FOILPATH_{name.upper()}`" not in README]
    assert not missing, f"README.md does not list {missing}"


def test_readme_names_every_benchmark_target():
    make = (REPO / "Makefile").read_text()
    names = re.search(r"^BENCHES := (.+)$", make, re.M)
    targets = [f"bench-{n}" for n in names.group(1).split()] if names else []
    assert targets, "no bench targets found in the Makefile"
    missing = [t for t in targets if f"make {t}" not in README]
    assert not missing, f"README.md does not mention {missing}"


def test_readme_images_exist():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert images
    missing = [p for p in images if not (REPO / p).is_file()]
    assert not missing, f"README.md shows missing images {missing}"
