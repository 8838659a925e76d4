"""The stubs in _core.pyi describe the compiled module: same names, same members."""

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import pfpendulum
from pfpendulum import _core

STUB = Path(pfpendulum.__file__).with_name("_core.pyi")


def stub_names():
    tree = ast.parse(STUB.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            # `X: TypeAlias = ...` names exist in the stub only, for typing.
            if not (isinstance(node.annotation, ast.Name) and node.annotation.id == "TypeAlias"):
                top.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {
                n.name
                for n in node.body
                if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
            } | {
                n.target.id
                for n in node.body
                if isinstance(n, ast.AnnAssign)
                and isinstance(n.target, ast.Name)
                and not n.target.id.startswith("_")
            }
    return top, members


def test_stub_file_is_installed_with_the_package():
    assert STUB.is_file()
    assert STUB.with_name("py.typed").is_file()


def test_every_public_name_is_stubbed_and_exists():
    top, members = stub_names()

    def is_public(n):
        return not n.startswith("_") or n == "__version__"

    runtime = {n for n in dir(_core) if is_public(n)}
    # Private names (the compiled model's kernel, a stub-only Protocol) are
    # checked by stubtest.
    assert runtime == {n for n in top if is_public(n)}
    for cls, names in members.items():
        if not is_public(cls):
            continue
        obj = getattr(_core, cls)
        public = {n for n, _ in inspect.getmembers(obj) if not n.startswith("_") and n != "mro"}
        assert public <= names, f"{cls}: not stubbed: {public - names}"
        # Fields that a class exposes per instance (Scenario's) must exist there.
        missing = names - public
        if missing:
            instance = obj()
            assert all(hasattr(instance, n) for n in missing), f"{cls}: {missing}"


def test_mypy_stubtest_passes():
    """The stubs agree with the compiled module, signatures included."""
    allowlist = Path(__file__).with_name("stubtest_allowlist.txt")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy.stubtest",
            "pfpendulum._core",
            "--allowlist",
            str(allowlist),
            "--mypy-config-file",
            str(Path(__file__).with_name("stubtest_mypy.ini")),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
