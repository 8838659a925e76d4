"""The Rust crate's imports run one way, down the floors (DESIGN.md): no circle
between two files, and no arrow from a floor up to a higher one.

The graph is read from the sources: every ``use`` of ``crate::``, ``super::``,
``self::`` or a child module, and every inline ``crate::``/``super::`` path,
outside ``#[cfg(test)] mod tests``. A parent's ``pub use`` of its children's
items (``plant/mod.rs`` re-exporting ``World``) is the module's public face,
not a dependency of the parent, and is left out.
"""

from __future__ import annotations

import re
from pathlib import Path

RUST = Path(__file__).resolve().parents[1] / "rust"

#: The floors, lowest first: a module may use its own floor and those below.
FLOORS = {
    "rng": 0,
    "named": 0,
    "error": 0,
    "check": 0,
    "pool": 0,
    "filter": 1,
    "model": 1,
    "plant": 2,
    "control": 3,
    "episode": 4,
    "python": 5,
}

Module = tuple[str, ...]

USE = re.compile(r"^\s*(pub(?:\([^)]*\))?\s+)?use\s+([^;]+);", re.M)
INLINE = re.compile(r"(?<![\w:])((?:crate|super)(?:::\w+)+)")


def module_of(root: Path, path: Path) -> Module:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return tuple(parts)


def resolve(modules: set[Module], here: Module, path: str) -> Module | None:
    """The module a path names (its longest prefix that is a module)."""
    segs = [s for s in path.split("::") if s]
    if not segs:
        return None
    if segs[0] == "crate":
        base: Module = ()
        segs = segs[1:]
    elif segs[0] == "super":
        base = here
        while segs and segs[0] == "super":
            base, segs = base[:-1], segs[1:]
    elif segs[0] == "self":
        base, segs = here, segs[1:]
    elif (*here, segs[0]) in modules:
        base = here
    else:
        return None  # another crate
    found = None
    for i in range(len(segs) + 1):
        if (m := base + tuple(segs[:i])) in modules:
            found = m
    return found


def import_graph(root: Path) -> dict[Module, set[Module]]:
    files = {p: p.read_text(encoding="utf-8") for p in root.rglob("*.rs")}
    modules = {module_of(root, p) for p in files}
    edges: dict[Module, set[Module]] = {}
    for path, text in files.items():
        here = module_of(root, path)
        parent = path.name in ("mod.rs", "lib.rs")
        text = re.split(r"#\[cfg\(test\)\]\s*mod tests", text)[0]
        text = re.sub(r"//[^\n]*", "", text)
        names = []
        for m in USE.finditer(text):
            if parent and m.group(1):
                continue
            body = " ".join(m.group(2).split())
            head, _, rest = body.partition("{")
            if rest:
                items = rest.rsplit("}", 1)[0].split(",")
                names += [head + x.strip().split(" ")[0] for x in items if x.strip()]
            else:
                names.append(head.rstrip(":"))
        names += [m.group(1) for m in INLINE.finditer(text)]
        for name in names:
            target = resolve(modules, here, name.replace("::self", ""))
            if target is not None and target != here:
                edges.setdefault(here, set()).add(target)
    return edges


def cycles(edges: dict[Module, set[Module]]) -> set[tuple[Module, ...]]:
    found: set[tuple[Module, ...]] = set()

    def walk(node: Module, stack: list[Module]) -> None:
        for nxt in edges.get(node, ()):
            if nxt in stack:
                found.add(tuple(stack[stack.index(nxt) :]))
            elif len(stack) < 40:
                walk(nxt, [*stack, nxt])

    for node in list(edges):
        walk(node, [node])
    return found


def upward(edges: dict[Module, set[Module]]) -> list[tuple[Module, Module]]:
    return [
        (a, b)
        for a, targets in edges.items()
        for b in targets
        if a and b and a[0] != b[0] and FLOORS[a[0]] < FLOORS[b[0]]
    ]


def test_the_crates_imports_have_no_circle_and_no_arrow_up():
    edges = import_graph(RUST)
    assert sum(map(len, edges.values())) > 150  # the graph was read
    assert ("plant", "world") in edges and ("plant", "endless") in edges[("plant", "world")]
    tops = {m[0] for m in edges if m} | {t[0] for ts in edges.values() for t in ts if t}
    assert tops == set(FLOORS), "a top module without a floor"
    assert cycles(edges) == set()
    assert upward(edges) == []


def test_the_checker_finds_a_circle_and_an_arrow_up(tmp_path):
    """What the crate had before the house issue: world.rs and endless.rs
    importing each other, and plant/debris.rs reaching up to episode/."""
    files = {
        "lib.rs": "pub mod plant;\npub mod episode;\n",
        "plant/mod.rs": "pub mod world;\npub mod endless;\npub mod debris;\n"
        "pub use world::World;\n",
        "plant/world.rs": "use super::endless::{DebrisField, PieceBody};\n",
        "plant/endless.rs": "use super::world::{BodyKind, BodyPose};\n",
        "plant/debris.rs": "fn f() { crate::episode::field::Short(1.0); }\n",
        "episode/mod.rs": "pub mod field;\n",
        "episode/field.rs": "use crate::plant::World;\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    edges = import_graph(tmp_path)
    assert {frozenset(c) for c in cycles(edges)} == {
        frozenset({("plant", "world"), ("plant", "endless")})
    }
    assert upward(edges) == [(("plant", "debris"), ("episode", "field"))]
