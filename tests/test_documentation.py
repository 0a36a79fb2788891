"""The documentation a user reads: self-contained (no references to a specification or to issue
numbers outside the repository), every document the README links exists, and the results block
of the README is the generator's."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Code, docs, FMU sources, rig and campaign files a user reads (tests included: they are examples).
READ_BY_USERS = [*ROOT.glob("README.md"), *ROOT.glob("docs/*.md"), *ROOT.glob("src/**/*.py"),
                 *ROOT.glob("build_fmu.py"), *ROOT.glob("benchmarks/*.py"),
                 *ROOT.glob("examples/*.py"), *ROOT.glob("tests/**/*.py"), *ROOT.glob("tests/c_host/*.c"),
                 *ROOT.glob("fmu_src/*.py"), *ROOT.glob("fmu_src/*.c"), *ROOT.glob("fmu_src/python_embedding.h"),
                 *ROOT.glob("fmu_src/*.md"), *ROOT.glob("ssp/campaigns/*.toml"),
                 *ROOT.glob("ssp/*/SystemStructure.ssd")]
FOREIGN = re.compile(r"\bSPEC\b ?(section )?\d|\b[Ii]ssue \d+|issue notes|\.\./shared")


def test_nothing_cites_a_specification_or_an_issue_the_user_does_not_have():
    found = []
    for path in READ_BY_USERS:
        if path.is_file() and path.name != Path(__file__).name:
            for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
                if FOREIGN.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:100]}")
    assert not found, "\n".join(found[:40])


def test_every_document_the_readme_links_exists():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#]+)\)", text)
    assert links
    missing = [link for link in links if not link.startswith("http") and not (ROOT / link).exists()]
    assert not missing


def test_the_readme_is_product_documentation_of_about_two_to_three_hundred_lines():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert 150 <= len(lines) <= 320


def test_the_readme_accuracy_block_is_the_generated_one():
    """The README's accuracy table is written by ``python -m vehicle_rigs results-page`` from the
    campaigns' recorded runs, with the set and commands it came from (never typed by hand)."""
    from vehicle_rigs.results_page import README_BEGIN, README_END

    text = (ROOT / "README.md").read_text()
    block = text.split(README_BEGIN, 1)[1].split(README_END, 1)[0]
    assert "| estimate | median | 95th percentile | worst | runs |" in block
    assert "Measured on the **" in block and "python -m vehicle_rigs results-page" in block
    page = (ROOT / "docs" / "results.md").read_text()
    assert page.startswith("# Results") and "Generated from the **" in page
