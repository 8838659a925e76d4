"""The docs' measured figures agree with the scripts that print them (issue 21).

docs/interpretation.md marks every figure that docs/measure_interpretation.py
writes; the cheap sections run again here, in full, and must give the page's
text exactly. Figures quoted from another generated page (``<!--q:PATH-->``)
must be in that page. The expensive sections (the hinge, variant and debris
tables: a minute of world episodes) are checked by
``python docs/measure_interpretation.py --check``, not here.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

import pfpendulum as pf

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "interpretation.md"


def _script():
    spec = importlib.util.spec_from_file_location(
        "measure_interpretation", ROOT / "docs" / "measure_interpretation.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


mi = _script()

# Each under 5 s on one core; the rest take 10-30 s each.
CHEAP = ["eom", "eom10", "pf", "swing", "occupancy", "estimation", "lqr"]


@pytest.mark.parametrize("section", CHEAP)
def test_a_cheap_section_gives_the_pages_text(section):
    page = PAGE.read_text()
    figures = mi.measured([section])
    assert figures, f"{section} measured nothing"
    assert mi.differences(page, figures) == []


def test_every_marked_figure_belongs_to_a_section():
    marks = mi.marked(PAGE.read_text())
    # The page marks tables and prose figures of every section.
    assert {k.split(".")[0] for k in marks} == set(mi.SECTIONS)
    # And none of them is left empty.
    assert [k for k, v in marks.items() if not v.strip()] == []


def test_a_wrong_figure_is_caught_and_rewritten():
    page = PAGE.read_text()
    figures = mi.measured(["swing"])
    key = "swing.end"
    wrong = page.replace(f"<!--m:{key}-->{figures[key]}<!--/m-->", f"<!--m:{key}-->9.99 s<!--/m-->")
    assert wrong != page
    assert mi.differences(wrong, figures) == [
        f"{key}: the page says '9.99 s', measured {figures[key]!r}"
    ]
    assert mi.rewrite(wrong, figures) == page
    # A table block too, and a figure the page lacks.
    blocked = "x\n<!-- measured: a.table -->\nold\n<!-- /measured -->\ny"
    assert mi.rewrite(blocked, {"a.table": "new\nrows"}) == (
        "x\n<!-- measured: a.table -->\nnew\nrows\n<!-- /measured -->\ny"
    )
    empty = (
        "<!-- measured: a.t -->\n<!-- /measured -->\n<!-- measured: b.t -->\nB\n<!-- /measured -->"
    )
    assert mi.marked(empty) == {"a.t": "", "b.t": "B"}
    assert mi.differences(empty, {"c.x": "1"}) == ["c.x: not on the page (measured '1')"]


QUOTED = ["README.md", "docs/interpretation.md", "docs/cluster.md"]


@pytest.mark.parametrize("doc", QUOTED)
def test_quoted_figures_are_in_their_source(doc):
    text = (ROOT / doc).read_text()
    quotes = mi.QUOTE.findall(text)
    missing = [(src, q) for src, q in quotes if q not in (ROOT / src).read_text()]
    assert missing == []


def test_readme_and_interpretation_quote_their_sources():
    # The checks above are not vacuous: the pages quote.
    assert len(mi.QUOTE.findall((ROOT / "README.md").read_text())) >= 20
    assert len(mi.QUOTE.findall(PAGE.read_text())) >= 5


def test_the_cluster_pages_episode_size_is_what_its_command_prints():
    text = (ROOT / "docs" / "cluster.md").read_text().replace("\n", " ")
    m = re.search(r'`python -c "(.*?)"` prints (\d+)', text)
    assert m, "docs/cluster.md lost its command"
    out = subprocess.run(
        [sys.executable, "-c", m.group(1)], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == m.group(2)
    rows = re.search(r"an episode of 10 s \((\d+) rows", text)
    episode = pf.run_episode(pf.Scenario(plant="analytic", controller="lqr", duration=10.0))
    assert rows and int(rows.group(1)) == len(episode.time)
    assert round(int(m.group(2)) / 1000) == int(re.search(r"to (\d+) KB", text).group(1))
