"""docs/BENCHMARKS.md's sections: the measured ones (`make bench`, `bench_realtime.py --write`)
replaced, the written ones (how a figure was reached, what was tried and left out) kept.

A section runs from its `## ` heading to the next. A measured section is known by its heading; a
written section stays after the measured section it followed, in its order, so a benchmark run
never loses what was written about it."""

from __future__ import annotations

from pathlib import Path

Section = list[str]  # its lines, the heading first (the document's opening: no heading)


def split(text: str) -> list[Section]:
    """The document's sections in order; the first is what comes before the first heading."""
    out: list[Section] = [[]]
    for line in text.splitlines():
        if line.startswith("## "):
            out.append([])
        out[-1].append(line)
    return out


def _heading(section: Section) -> str | None:
    return section[0] if section and section[0].startswith("## ") else None


def _trimmed(section: Section) -> Section:
    lines = list(section)
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def merge(old: str, measured: list[Section]) -> str:
    """`measured` (the opening first, then one section per heading) in their order, each
    followed by the written sections that followed it in `old`; written sections whose measured
    section is gone come last."""
    headings = {_heading(s) for s in measured}
    after: dict[str | None, list[Section]] = {}
    anchor: str | None = None
    for s in split(old):
        h = _heading(s)
        if h in headings:
            anchor = h
        elif _trimmed(s):
            after.setdefault(anchor, []).append(s)
    blocks: list[Section] = []
    for s in measured:
        blocks.append(s)
        blocks += after.pop(_heading(s), [])
    for rest in after.values():
        blocks += rest
    return "\n\n".join("\n".join(_trimmed(b)) for b in blocks if _trimmed(b)) + "\n"


def write(measured: list[Section], doc: Path) -> None:
    """Replace the measured sections of `doc` (a missing file: just them)."""
    old = doc.read_text() if doc.exists() else ""
    doc.write_text(merge(old, measured))


def replace_one(section: Section, doc: Path) -> None:
    """Replace one measured section of `doc` in place, or add it at the end; every other
    section (measured by another run, or written) stays as it is."""
    old = split(doc.read_text()) if doc.exists() else [[]]
    h = _heading(section)
    at = next((i for i, s in enumerate(old) if _heading(s) == h), None)
    if at is None:
        old.append(section)
    else:
        old[at] = section
    doc.write_text("\n\n".join("\n".join(_trimmed(b)) for b in old if _trimmed(b)) + "\n")
