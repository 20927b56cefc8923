#!/usr/bin/env python3
"""Point citations of the old out-of-repository notes at the in-repository reference documents.

    SCIP_NOTES 1.3            -> docs/SCIP.md 1.3
    SCIP_NOTES section 5      -> docs/SCIP.md section 5
    /work/shared/SCIP_NOTES.md -> docs/SCIP.md
    MAVLINK_NOTES 4.1         -> docs/MAVLINK.md 4.1
    DESIGN.md section 5       -> docs/METHOD.md section 5
    DESIGN section 6          -> docs/METHOD.md section 6
    (NOTES 9.1) in emulators/pixhawk/ -> (docs/MAVLINK.md 9.1)

Only the document's name is rewritten; the section numbers after it stay as they are, and each
one is checked against the numbered headings of the target document ("## 1.3 ...", "### 8.12
Pitfall 12: ...", "### 5.7 Step 7: ..."). "pitfall N" is looked up as a heading containing
"Pitfall N", "step N" of the method as section 5.N.

Usage:
    python3 tools/cite_docs.py            rewrite the files, report what changed
    python3 tools/cite_docs.py --dry-run  report what would change, change nothing
    python3 tools/cite_docs.py --check    change nothing; exit 1 if a citation of a file outside
                                          the repository remains or a cited section is missing
Exit status: 0 fine, 1 something to fix (see the report), 2 usage error.
Python 3.11, standard library only.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SELF = Path(__file__).resolve()

# Where citations may live.
SCAN_DIRS = (
    "harness",
    "emulators",
    "nav/src",
    "nav/tests",
    "nav/benches",
    "examples",
    "tests",
    "docs",
    "tools",
)
SCAN_FILES = ("README.md", "Makefile")
SUFFIXES = {".py", ".rs", ".md", ".toml", ".txt"}  # .txt: the SCIP exchange vectors cite too
SKIP_PARTS = {
    "target",
    ".venv",
    "__pycache__",
    ".git",
    ".pytest_cache",
    ".hypothesis",
    "node_modules",
}

SCIP, MAVLINK, METHOD = "docs/SCIP.md", "docs/MAVLINK.md", "docs/METHOD.md"

# The outside names, longest forms first. Group "doc" picks the target.
NAME_RE = re.compile(
    r"""
    (?P<path>`?(?:/work/shared/|\.\./shared/|(?<![\w/.-])shared/)
        (?P<pname>SCIP_NOTES|MAVLINK_NOTES|DESIGN)\.md`?)
    | (?P<name>(?<![\w/])(?:SCIP_NOTES|MAVLINK_NOTES)(?:\.md)?(?![\w]))
    | (?P<design>(?<![\w/])DESIGN(?:\.md(?![\w])|(?=\s+(?:section|sections|step|steps|§)\b)))
    | (?P<bare>(?<![\w/])NOTES(?=\s+\d))
    """,
    re.VERBOSE,
)
# What --check looks for besides the names above (anything pointing outside the repository).
OUTSIDE_RE = re.compile(
    r"SCIP_NOTES|MAVLINK_NOTES|(?<![\w/])DESIGN\.md|(?<![\w/])DESIGN\s+(?:section|step)"
    r"|\.\./shared|(?<![\w/.-])shared/|/work/shared|(?<![\w/])NOTES\s+\d"
)

TARGET_OF = {"SCIP_NOTES": SCIP, "MAVLINK_NOTES": MAVLINK, "DESIGN": METHOD}

# The citation tail after a name: section numbers, ranges, lists, "pitfall N", "step N".
NUM = r"\d+(?:\.\d+)*"
COMMENT_LEAD = re.compile(r"\n[ \t]*(?://[/!]?|#|\*|--)?[ \t]*")


@dataclass
class Ref:
    kind: str  # "section" | "pitfall" | "step" | "note"
    value: str
    section: str | None = None  # for a step: the section it belongs to

    def __str__(self) -> str:
        if self.kind == "section":
            return self.value
        if self.kind == "step" and self.section:
            return f"{self.section} step {self.value}"
        return f"{self.kind} {self.value}"


@dataclass
class Citation:
    path: Path
    line: int
    old: str
    new: str
    target: str | None  # None: could not be mapped
    refs: list[Ref] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    text: str = ""  # the source line, for the report


def parse_refs(tail: str) -> list[Ref]:
    """The references right after a name, e.g. ' 2.2-2.4, 6.1): ...' or ' section 5 steps 1-7'."""
    s = COMMENT_LEAD.sub(" ", tail)
    s = re.sub(r"^\s*\((?=\s*sections?\b)", " ", s)  # "`.../X.md` (sections 1, 3)"
    refs: list[Ref] = []
    pos = 0
    kind = "section"
    section: str | None = None
    first = True
    connector = re.compile(r"\s*(?:,|/|\band\b|-|–|to\b)\s*")
    keyword = re.compile(r"\s*(sections?\b|§|pitfalls?\b|steps?\b|notes?\b)\.?\s*", re.I)
    number = re.compile(r"\s*(" + NUM + r")(?!\w)")
    while True:
        start = pos
        if not first:
            m = connector.match(s, pos)
            if not m:
                break
            pos = m.end()
        k = keyword.match(s, pos)
        if k:
            word = k.group(1).lower().rstrip("s")
            kind = {
                "section": "section",
                "§": "section",
                "pitfall": "pitfall",
                "step": "step",
                "note": "note",
            }[word]
            pos = k.end()
        n = number.match(s, pos)
        if not n:
            pos = start
            break
        value = n.group(1)
        pos = n.end()
        if kind == "section":
            section = value
            refs.append(Ref("section", value))
        elif kind == "step":
            refs.append(Ref("step", value, section))
        elif kind == "note":
            refs.append(Ref("note", value, section))
        else:
            refs.append(Ref("pitfall", value))
        first = False
        # "SCIP_NOTES 2.7 note 3": a keyword may follow a number without a connector.
        k2 = re.match(r"\s+(?=(?:sections?|pitfalls?|steps?|notes?)\s+\d)", s[pos:], re.I)
        if k2:
            s = s[:pos] + "," + s[pos + k2.end() :]
    return refs


class Headings:
    """The numbered headings of the target documents."""

    def __init__(self) -> None:
        self._cache: dict[str, tuple[set[str], set[str]] | None] = {}

    def of(self, doc: str) -> tuple[set[str], set[str]] | None:
        if doc not in self._cache:
            p = ROOT / doc
            if not p.is_file():
                self._cache[doc] = None
            else:
                numbers: set[str] = set()
                pitfalls: set[str] = set()
                for line in p.read_text(encoding="utf-8").splitlines():
                    m = re.match(r"#{1,6}\s+(" + NUM + r")\.?\s", line)
                    if m:
                        numbers.add(m.group(1))
                        pm = re.search(r"\bPitfall\s+(\d+)\b", line)
                        if pm:
                            pitfalls.add(pm.group(1))
                self._cache[doc] = (numbers, pitfalls)
        return self._cache[doc]

    def missing(self, doc: str, refs: list[Ref]) -> list[str]:
        found = self.of(doc)
        if found is None:
            return [f"{doc} does not exist"]
        numbers, pitfalls = found
        out = []
        for r in refs:
            if r.kind == "section" and r.value not in numbers:
                out.append(f"section {r.value}")
            elif r.kind == "pitfall" and r.value not in pitfalls:
                out.append(f"pitfall {r.value}")
            elif r.kind == "step":
                # Steps are the method's (section 5) unless a section was named first.
                sec = r.section or ("5" if doc == METHOD else None)
                key = f"{sec}.{r.value}" if sec else r.value
                if key not in numbers:
                    out.append(f"step {r.value} (section {key})")
            # "note N" lives inside its section's text; the section itself was checked.
        return out


def bare_target(path: Path) -> str | None:
    rel = path.relative_to(ROOT).as_posix()
    if rel.startswith(("emulators/pixhawk/", "tests/pixhawk/")):
        return MAVLINK
    if rel.startswith(("emulators/scip/", "tests/scip/", "nav/src/scip/")):
        return SCIP
    return None


def files() -> list[Path]:
    out: list[Path] = []
    for d in SCAN_DIRS:
        base = ROOT / d
        if not base.is_dir():
            continue
        for p in sorted(base.rglob("*")):
            if not p.is_file() or p.suffix not in SUFFIXES:
                continue
            if SKIP_PARTS & set(p.relative_to(ROOT).parts):
                continue
            if p.resolve() == SELF:
                continue  # this script names the old files on purpose
            out.append(p)
    for f in SCAN_FILES:
        p = ROOT / f
        if p.is_file():
            out.append(p)
    return out


def line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def rewrite(path: Path, text: str, heads: Headings) -> tuple[str, list[Citation]]:
    cites: list[Citation] = []
    parts: list[str] = []
    last = 0
    for m in NAME_RE.finditer(text):
        old = m.group(0)
        if m.group("path"):
            target = TARGET_OF[m.group("pname")]
            new = f"`{target}`" if old.startswith("`") and old.endswith("`") else target
        elif m.group("name"):
            target = TARGET_OF[old.removesuffix(".md")]
            new = target
        elif m.group("design"):
            target = METHOD
            new = target
        else:
            target = bare_target(path)
            new = target if target else old
        tail = text[m.end() : m.end() + 240]
        refs = parse_refs(tail)
        ln = line_of(text, m.start())
        line_text = text.splitlines()[ln - 1].strip() if text else ""
        c = Citation(path, ln, old, new, target, refs, text=line_text)
        if target:
            c.missing = heads.missing(target, refs)
        cites.append(c)
        parts.append(text[last : m.start()])
        parts.append(new)
        last = m.end()
    parts.append(text[last:])
    return "".join(parts), cites


def leftovers(text: str) -> list[tuple[int, str]]:
    return [(line_of(text, m.start()), m.group(0)) for m in OUTSIDE_RE.finditer(text)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--dry-run", action="store_true", help="report planned changes, change nothing")
    g.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 if a citation outside the repository remains",
    )
    ap.add_argument("-q", "--quiet", action="store_true", help="only the summary")
    args = ap.parse_args(argv)
    write = not (args.dry_run or args.check)

    heads = Headings()
    all_cites: list[Citation] = []
    changed_files = 0
    remaining: list[tuple[Path, int, str]] = []
    for p in files():
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        if not OUTSIDE_RE.search(text):
            continue
        new_text, cites = rewrite(p, text, heads)
        all_cites += cites
        if args.check:
            remaining += [(p, ln, s) for ln, s in leftovers(text)]
            continue
        if new_text != text:
            changed_files += 1
            if write:
                p.write_text(new_text, encoding="utf-8")
        remaining += [(p, ln, s) for ln, s in leftovers(new_text)]

    # Citations already rewritten must still point at existing sections.
    already = check_rewritten(heads)

    verb = "would rewrite" if args.dry_run else ("found" if args.check else "rewrote")
    if not args.quiet:
        for c in all_cites:
            rel = c.path.relative_to(ROOT).as_posix()
            refs = ", ".join(str(r) for r in c.refs) or "(whole document)"
            status = (
                "UNMAPPED"
                if c.target is None
                else ("MISSING " + "; ".join(c.missing) if c.missing else "ok")
            )
            print(f"{rel}:{c.line}: {c.old!r} -> {c.new!r} [{refs}] {status}")
    per_target = Counter(c.target or "unmapped" for c in all_cites)
    unmapped = [c for c in all_cites if c.target is None]
    missing = [c for c in all_cites if c.missing]
    print()
    print(
        f"{verb} {len(all_cites)} citation(s) in "
        f"{len({c.path for c in all_cites})} file(s)"
        + (f"; {changed_files} file(s) changed" if write else "")
    )
    for t, n in sorted(per_target.items()):
        print(f"  {t}: {n}")
    for c in unmapped:
        print(f"UNMAPPED {c.path.relative_to(ROOT)}:{c.line}: {c.old!r} in: {c.text}")
    for c in missing:
        print(
            f"MISSING SECTION {c.path.relative_to(ROOT)}:{c.line}: {c.new} {', '.join(c.missing)}"
        )
    for p, ln, what in already:
        print(f"MISSING SECTION {p.relative_to(ROOT)}:{ln}: {what}")
    if not args.dry_run:
        for p, ln, s in remaining:
            print(
                f"OUTSIDE {p.relative_to(ROOT)}:{ln}: {s!r} still cites a file outside the "
                "repository"
            )
    bad = bool(unmapped or missing or already or (remaining and not args.dry_run))
    if args.check and not bad:
        print("no citation of a file outside the repository remains")
    return 1 if bad else 0


REWRITTEN_RE = re.compile(r"(?<![\w/])docs/(SCIP|MAVLINK|METHOD)\.md\b`?")


def check_rewritten(heads: Headings) -> list[tuple[Path, int, str]]:
    """Citations already in the new form whose sections do not exist."""
    out = []
    for p in files():
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for m in REWRITTEN_RE.finditer(text):
            doc = f"docs/{m.group(1)}.md"
            refs = parse_refs(text[m.end() : m.end() + 240])
            for what in heads.missing(doc, refs):
                out.append((p, line_of(text, m.start()), f"{doc} {what}"))
    return out


if __name__ == "__main__":
    sys.exit(main())
