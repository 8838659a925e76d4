"""The ``pfpendulum`` command: reproduce --quick writes everything; bad arguments fail clearly."""

import dataclasses
import re
import subprocess
import sys

import matplotlib
import pytest

from pfpendulum import cli
from pfpendulum.paper import Config, figures, runner

FIGURES = [
    "fig05_particle_count.png",
    "fig06_angle_eom_no_debris.png",
    "fig07_position_eom_no_debris.png",
    "fig08_angle_eom_22x5mm.png",
    "fig09_position_eom_22x5mm.png",
    "fig10_angle_pf_22x5mm.png",
    "fig11_position_pf_22x5mm.png",
    "fig12_force_pf_22x5mm.png",
    "fig15_angle_pf_more5mm.png",
    "fig16_position_pf_more5mm.png",
    "fig17_force_pf_more5mm.png",
    "fig18_angle_pf_more10mm.png",
    "fig19_position_pf_more10mm.png",
    "fig20_force_pf_more10mm.png",
    "survival_curves.png",
    "survival_by_size.png",
    "survival_by_size_patch.png",
    "survival_by_density.png",
    "summary.png",
    "debris_path.png",
    "filters_in_the_loop.png",
]
VERDICT = re.compile(r"\*\*(reproduced|not reproduced|reproduced only under [a-z ]+)")


def test_reproduce_quick_writes_every_figure_and_the_report(tmp_path, capsys):
    out = tmp_path / "run"
    backend = matplotlib.get_backend()
    assert cli.main(["reproduce", "--quick", "--seeds", "2", "--out", str(out)]) == 0
    # The figures are drawn without pyplot: the caller's backend is left alone.
    assert matplotlib.get_backend() == backend
    for name in FIGURES:
        path = out / name
        assert path.is_file(), name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    # One animation of the pf variant over the endless field.
    assert (out / figures.GIF_NAME).read_bytes()[:6] == b"GIF89a"
    report = (out / "report.md").read_text(encoding="utf-8")
    rows = [line for line in report.splitlines() if line.startswith("| ")]
    # The verdict on the endless field is the sixth column of the claims' table.
    claims = [r for r in rows if VERDICT.search(r.split(" | ")[5] if r.count(" | ") > 5 else "")]
    # One row per claim: Fig. 5, Figs 6-7, 8-9, 10-11, 10 (x2), 12, 15-17, 18-20, VI-A, VII.
    assert len(claims) == 11
    cells = [r.removeprefix("| ").removesuffix(" |").split(" | ") for r in claims]
    # Verdicts known without the run. With 2 seeds a Wilson 95 % interval always
    # holds 1/2 ([0.34, 1] at 2/2, [0, 0.66] at 0/2), so no claim that the pole is
    # held, or lost after being held, is reproduced on any ground, and neither is
    # VII's "somewhere significantly better" (its sweep runs on the endless field
    # and the patch only).
    survival = {"Figs 6-7", "Figs 8-9", "Figs 10-11", "Figs 15-17", "Figs 18-20", "VI-A"}
    for c in cells:
        if c[0] in survival:
            assert c[-5:] == ["**not reproduced**", *["not reproduced"] * 4], c[0]
    assert cells[-1][0] == "VII"
    assert cells[-1][-5:] == ["**not reproduced**", "not reproduced", "-", "-", "-"]
    # Both literal laws fall in every seed, within a second (docs/reproduction.md:
    # eom at 0.84-0.86 s, pf at 0.53-0.62 s; 20 of 20), well inside the 5 s episodes;
    # the literal pf estimate is then 0.19 rad off, so φ̂ "tracks φ" at most under
    # the variant.
    for c in cells:
        if c[0] in survival:
            assert c[2].startswith("**0/2 up**") and "(fallen 2)" in c[2], c[0]
    tracks = next(c for c in cells if c[1].startswith("φ̂ tracks φ"))
    assert tracks[-5].strip("*") in {"not reproduced", "reproduced only under pf variant"}
    assert "2 seeds per setting" in report
    assert f"({figures.GIF_NAME})" in report
    for name in FIGURES:
        assert f"({name})" in report
    assert str(out / "report.md") in capsys.readouterr().out


def simulated_steps(config: Config) -> int:
    """Control steps over every episode of a run: its cost, whatever the machine."""
    return sum(round(s.duration / s.dt) for b in runner.batches(config).values() for s in b)


def test_quick_runs_every_setting_at_a_sixth_of_the_default_cost():
    """Regression (issue 9): this used to time the quick run against a wall-clock
    limit, which fails on a busy machine. The size of the run is what --quick
    promises; Config documents the default at 3 minutes and quick at 30 s."""
    quick, default = Config.quick(), Config.default()
    assert simulated_steps(quick) * 180 <= simulated_steps(default) * 30
    # The test above runs fewer seeds still.
    assert simulated_steps(Config.quick(seeds=2)) < simulated_steps(quick)

    # Every setting, law, ground, K and fix of the default run, at fewer debris
    # sizes and densities.
    def kinds(config):
        return {
            dataclasses.replace(cell, debris_size=None, debris_per_metre=None)
            for cell in runner.batches(config)
        }

    assert kinds(quick) == kinds(default)
    assert set(quick.sweep_sizes) < set(default.sweep_sizes)
    assert set(quick.sweep_densities) < set(default.sweep_densities)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "0"], "must be at least 1"),
        (["--seeds", "-3"], "must be at least 1"),
        (["--seeds", "many"], "expected a positive integer"),
        (["--threads", "0"], "must be at least 1"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_arguments_are_clear_errors(args, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["reproduce", *args])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    path = tmp_path / "file"
    path.write_text("x")
    assert cli.main(["reproduce", "--quick", "--out", str(path)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_python_dash_m_runs_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "pfpendulum", "reproduce", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0
    assert "--quick" in done.stdout and "--seeds" in done.stdout
