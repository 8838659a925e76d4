"""Compares the verdict table of two reproduction reports, verdict by verdict.

    python tools/compare_verdicts.py docs/reproduction.md reproduction/report.md

Reads the first markdown table of each file whose header names a "verdict"
column (report.md's claims table, which docs/reproduction.md holds too), and
prints every (claim, ground) whose verdict differs, then how many agree.
Exits 1 if a claim or a ground is in one table only.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path


def _cells(line: str) -> list[str]:
    # Split on the pipes that are not escaped (report.md writes |x| as \\|x\\|).
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def verdicts(path: Path) -> dict[tuple[str, str], dict[str, str]]:
    """{(paper, claim): {verdict column: verdict}} of the first verdict table."""
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        header = _cells(line) if line.startswith("|") else []
        columns = [j for j, name in enumerate(header) if name.startswith("verdict")]
        if columns:
            table: dict[tuple[str, str], dict[str, str]] = {}
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                cells = _cells(row)
                key = (cells[0], cells[1])
                table[key] = {header[j]: cells[j].strip("*") for j in columns}
            return table
    raise SystemExit(f"{path}: no table with a verdict column")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    a, b = verdicts(args.before), verdicts(args.after)
    if a.keys() != b.keys():
        print(f"claims in one table only: {sorted(a.keys() ^ b.keys())}")
        return 1
    same = changed = 0
    for key, row in a.items():
        if row.keys() != b[key].keys():
            print(f"{key}: grounds differ: {sorted(row.keys() ^ b[key].keys())}")
            return 1
        for ground, verdict in row.items():
            if b[key][ground] == verdict:
                same += 1
            else:
                changed += 1
                print(f"{key[0]} | {key[1]} | {ground}: {verdict!r} -> {b[key][ground]!r}")
    print(f"{same} verdicts unchanged, {changed} changed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
