"""Importing pfpendulum has no side effects on matplotlib.

Regression (issue 9): plots.py called ``matplotlib.use("Agg")`` at import, which
switched a notebook's inline backend to Agg, so that figures no longer showed.
Each test runs in a fresh interpreter, with a backend preset that no module of
the package would choose, and imports every module.
"""

import json
import os
import pkgutil
import subprocess
import sys

import pytest

import pfpendulum

# Every module but __main__, whose import would run the command.
MODULES = [
    "pfpendulum",
    *(
        m.name
        for m in pkgutil.walk_packages(pfpendulum.__path__, prefix="pfpendulum.")
        if m.name != "pfpendulum.__main__"
    ),
]

PROBE = """
import importlib, json, sys
import matplotlib
{preset}
before = matplotlib.get_backend()
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps({{"before": before, "after": matplotlib.get_backend(),
                   "pyplot": "matplotlib.pyplot" in sys.modules}}))
"""


def probe(preset: str, env: dict[str, str]) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(preset=preset), *MODULES],
        capture_output=True,
        text=True,
        check=False,
        env={**{k: v for k, v in os.environ.items() if k != "MPLBACKEND"}, **env},
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_every_module_is_probed():
    assert {"pfpendulum._plots", "pfpendulum.paper.report", "pfpendulum.cli"} <= set(MODULES)


@pytest.mark.parametrize(
    "preset, env",
    [
        ("", {"MPLBACKEND": "svg"}),
        ('matplotlib.use("pdf")', {}),
    ],
    ids=["MPLBACKEND=svg", "matplotlib.use(pdf)"],
)
def test_importing_every_module_keeps_the_users_backend(preset, env):
    result = probe(preset, env)
    assert result["before"].lower() in ("svg", "pdf")
    assert result["after"] == result["before"]
    # Nor is pyplot, with its global figure manager, imported behind the user's back.
    assert not result["pyplot"]
