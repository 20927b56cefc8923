"""The layout stays as docs/ARCHITECTURE.md draws it: no import cycles and no import from a lower
floor to a higher one, in the Python packages and in the navigator's modules; one place starts a
navigator process; modules and Rust functions stay small unless they say why.

Imports are read from the source (ast for Python, `use`/`crate::` paths for Rust), counting
those inside functions and under TYPE_CHECKING: a cycle hidden in a function is still a cycle.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("harness", "emulators", "examples")
# Floors, lowest first: a module may import its own floor and those below, never one above.
FLOORS = (
    ("emulators",),
    ("examples",),
    ("harness",),
    ("harness.commands", "harness.pytest_plugin"),
    ("harness.cli",),
)
MAX_MODULE_LINES = 400
MAX_RUST_FN_LINES = 80
REASON = "Long because"


def _python_modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for f in (REPO / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(REPO).with_suffix("").parts)
            mods[name.removesuffix(".__init__")] = f
    return mods


def python_imports() -> dict[str, set[str]]:
    """Module -> the project modules it imports. `from pkg import sub` is an edge to `pkg.sub`
    alone when `sub` is a module (the package's own init runs for every submodule anyway)."""
    mods = _python_modules()
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                edges[m] |= {a.name for a in node.names if a.name in mods}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(parts + ([node.module] if node.module else []))
                for a in node.names:
                    if f"{base}.{a.name}" in mods:
                        edges[m].add(f"{base}.{a.name}")
                    elif base in mods:
                        edges[m].add(base)
        edges[m].discard(m)
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one member (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def floor_of(module: str) -> int:
    best, depth = -1, -1
    for i, prefixes in enumerate(FLOORS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > depth:
                best, depth = i, len(p)
    return best


def test_python_has_no_import_cycles():
    assert cycles(python_imports()) == []


def test_python_never_imports_a_higher_floor():
    upward = [f"{m} -> {t}" for m, ts in python_imports().items() for t in ts
              if floor_of(t) > floor_of(m)]
    assert upward == []


def test_the_checker_sees_a_cycle_and_an_upward_import():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert floor_of("harness.commands.run") > floor_of("harness.run") > floor_of("emulators.loop")


# --- the navigator -----------------------------------------------------------------------------

NAV_SRC = REPO / "nav" / "src"


def _strip_rust(text: str) -> str:
    """Source without comments, string and char literals (so braces and paths in them vanish)."""
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r'(?<!\w)r(#*)".*?"\1', '""', text, flags=re.S)
    text = re.sub(r'"(?:\\.|[^"\\])*"', '""', text)
    return re.sub(r"'(?:\\.|[^'\\])'", "' '", text)


def _without_test_modules(text: str) -> str:
    out, i = [], 0
    for m in re.finditer(r"#\[cfg\(test\)\]\s*mod\s+\w+\s*\{", text):
        if m.start() < i:
            continue
        out.append(text[i:m.start()])
        depth, j = 1, m.end()
        while j < len(text) and depth:
            depth += {"{": 1, "}": -1}.get(text[j], 0)
            j += 1
        i = j
    out.append(text[i:])
    return "".join(out)


def _rust_modules() -> dict[str, Path]:
    mods = {}
    for f in NAV_SRC.rglob("*.rs"):
        rel = f.relative_to(NAV_SRC).with_suffix("").parts
        if rel[0] == "bin" or rel in (("lib",), ("main",)):
            continue
        parts = rel[:-1] if rel[-1] == "mod" else rel
        mods["::".join(parts)] = f
    return mods


def rust_uses() -> dict[str, set[str]]:
    """Module -> the crate modules its non-test code names (`crate::a::b`, `super::c`)."""
    mods = _rust_modules()
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        code = _without_test_modules(_strip_rust(f.read_text()))
        parent = m.rpartition("::")[0] if f.name != "mod.rs" else m.rpartition("::")[0]
        own = m if f.name == "mod.rs" else parent
        for path in re.findall(r"\b(crate|super)((?:::\w+)+)", code):
            root, rest = path
            names = rest.strip(":").split("::")
            prefix = [] if root == "crate" else (own.split("::") if own else [])
            if root == "super" and f.name == "mod.rs":
                prefix = prefix[:-1]
            full = prefix + names
            target = next(("::".join(full[:k]) for k in range(len(full), 0, -1)
                           if "::".join(full[:k]) in mods), None)
            if target and target != m:
                edges[m].add(target)
        # `use crate::{a, b::c}` groups
        for group in re.findall(r"use\s+crate::\{([^}]*)\}", code):
            for item in group.split(","):
                head = item.strip().split("::")[0]
                if head in mods and head != m:
                    edges[m].add(head)
    return edges


def test_navigator_has_no_module_cycles():
    assert cycles(rust_uses()) == []


def test_navigator_method_never_reaches_the_program():
    # The library (the method's steps) knows nothing of the devices and the command line in app/.
    upward = [f"{m} -> {t}" for m, ts in rust_uses().items() for t in ts
              if not m.startswith("app") and t.startswith("app")]
    assert upward == []


def _rust_long_functions(path: Path) -> list[str]:
    raw = path.read_text().splitlines()
    text = _without_test_modules(_strip_rust(path.read_text()))
    lines = text.splitlines()
    # Line numbers of the code without tests no longer match the file; map by content instead.
    out = []
    i = 0
    while i < len(lines):
        m = re.match(r"\s*(?:pub(?:\([^)]*\))?\s+)?(?:const\s+)?(?:unsafe\s+)?fn\s+(\w+)", lines[i])
        if not m:
            i += 1
            continue
        depth, j, opened = 0, i, False
        while j < len(lines):
            depth += lines[j].count("{") - lines[j].count("}")
            opened |= "{" in lines[j]
            if opened and depth <= 0:
                break
            if not opened and lines[j].rstrip().endswith(";"):
                break  # a declaration without a body
            j += 1
        length = j - i + 1
        if opened and length > MAX_RUST_FN_LINES:
            name = m.group(1)
            k = next((n for n, line in enumerate(raw) if re.search(rf"\bfn\s+{name}\b", line)), 0)
            doc = []
            while k > 0 and raw[k - 1].strip().startswith(("///", "#[")):
                k -= 1
                doc.append(raw[k])
            if REASON not in "\n".join(doc):
                out.append(f"{path.relative_to(REPO)}: fn {name} is {length} lines")
        i = j + 1
    return out


def test_rust_functions_are_short_or_say_why():
    long = [x for f in sorted(NAV_SRC.rglob("*.rs")) for x in _rust_long_functions(f)]
    assert long == []


def _opening_comment(path: Path) -> str:
    text = path.read_text()
    if path.suffix == ".rs":
        return "\n".join(line for line in text.splitlines() if line.startswith("//!"))
    doc = ast.get_docstring(ast.parse(text))
    return doc or ""


@pytest.mark.parametrize("root", ["harness", "emulators", "examples", "tools", "nav/src"])
def test_modules_are_short_or_say_why(root):
    long = []
    for f in sorted((REPO / root).rglob("*.py" if root != "nav/src" else "*.rs")):
        n = len(f.read_text().splitlines())
        if n > MAX_MODULE_LINES and REASON not in _opening_comment(f):
            long.append(f"{f.relative_to(REPO)}: {n} lines")
    assert long == []


def test_one_place_starts_a_navigator():
    starters = []
    for pkg in PACKAGES:
        for f in sorted((REPO / pkg).rglob("*.py")):
            if re.search(r"\bPopen\(|\bos\.spawn|create_subprocess_exec|os\.fork\(", f.read_text()):
                starters.append(str(f.relative_to(REPO)))
    assert starters == ["harness/process.py"]
