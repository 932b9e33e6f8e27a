"""The docs describe the code as it is: every kind and model appears, every relative link resolves."""

from pathlib import Path
import re

import pytest

from redesign.models import model_names
from redesign.problems.registry import kind_names

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PROBLEM_FILES = (ROOT / "docs" / "problem-files.md").read_text()


@pytest.mark.parametrize("kind", kind_names())
def test_every_kind_is_in_the_kind_model_table(kind):
    table = PROBLEM_FILES.split("## Kinds and models", 1)[1].split("\n## ", 1)[0]
    assert f"`{kind}`" in table


@pytest.mark.parametrize("model", model_names())
def test_every_model_is_documented(model):
    assert f"`{model}`" in PROBLEM_FILES


LINKS = [(page, target) for page in PAGES
         for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page.read_text())
         if not re.match(r"[a-z]+:", target)]


@pytest.mark.parametrize("page, target", LINKS, ids=[f"{p.name}->{t}" for p, t in LINKS])
def test_relative_links_resolve(page, target):
    assert (page.parent / target).exists()


def test_docs_cite_nothing_outside_the_repository():
    for page in PAGES:
        text = page.read_text()
        assert "DESIGN.md" not in text and "../shared" not in text, page.name
