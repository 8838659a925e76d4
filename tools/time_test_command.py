"""Times each part of README.md's test command (the Quick start's second
command), run from the repository root, and prints a table of seconds.

    python tools/time_test_command.py            # run it here
    python tools/time_test_command.py --print    # only print its parts

For the figure the README quotes, run it on a fresh clone in a fresh virtual
environment, with pip's cache off and an empty CARGO_HOME, so that every
download and build is counted:

    git clone . /tmp/fresh && python -m venv /tmp/venv && . /tmp/venv/bin/activate
    cd /tmp/fresh && PIP_NO_CACHE_DIR=1 CARGO_HOME=$(mktemp -d) \\
        python tools/time_test_command.py

Stops at the first part that fails, as the command's ``&&`` does; each
part's output goes to ``test-command-logs/`` (git-ignored).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def parts() -> list[str]:
    """The README's test command, split at its ``&&``."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    quick = readme.split("## Quick start", 1)[1]
    blocks = re.findall(r"```sh\n(.*?)\n```", quick, re.S)
    if len(blocks) < 2:
        raise SystemExit("README.md: the Quick start has no second sh block")
    return [p.strip() for p in blocks[1].split("&&")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--print", action="store_true", help="only print the parts")
    args = parser.parse_args(argv)
    commands = parts()
    if args.print:
        print("\n".join(commands))
        return 0
    logs = ROOT / "test-command-logs"
    logs.mkdir(exist_ok=True)
    total = 0.0
    for i, command in enumerate(commands):
        start = time.perf_counter()
        with open(logs / f"{i:02d}.log", "w") as log:
            rc = subprocess.call(command, shell=True, cwd=ROOT, stdout=log, stderr=log)
        seconds = time.perf_counter() - start
        total += seconds
        print(f"{seconds:8.1f} s  {command}", flush=True)
        if rc != 0:
            print(f"exit {rc}: see {logs / f'{i:02d}.log'}")
            return rc
    print(f"{total:8.1f} s  in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
