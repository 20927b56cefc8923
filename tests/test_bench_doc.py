"""A benchmark run rewrites the measured sections of docs/BENCHMARKS.md and keeps the written
ones where they were (tools/bench_doc.py): `make bench` must never lose what was written about
how a figure was reached."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import bench_doc  # noqa: E402

OLD = """# Benchmarks

Measured on Monday.

## Speed

| old | table |

## Speed: how it was reached

Three rounds, written by hand.

## Real time

old figures

## make test

written too
"""


def measured(day: str) -> list[bench_doc.Section]:
    return bench_doc.split(f"# Benchmarks\n\nMeasured on {day}.\n\n## Speed\n\n| new | table |\n\n"
                           "## Real time\n\nnew figures\n")


def test_measured_sections_are_replaced_and_written_ones_kept_in_place():
    got = bench_doc.merge(OLD, measured("Tuesday"))
    assert got == """# Benchmarks

Measured on Tuesday.

## Speed

| new | table |

## Speed: how it was reached

Three rounds, written by hand.

## Real time

new figures

## make test

written too
"""


def test_merging_twice_changes_nothing_more():
    once = bench_doc.merge(OLD, measured("Tuesday"))
    assert bench_doc.merge(once, measured("Tuesday")) == once


def test_sections_this_run_did_not_measure_are_kept_and_so_is_their_order():
    only_real_time = bench_doc.split("# Benchmarks\n\n## Real time\n\nnew figures\n")
    got = bench_doc.merge(OLD, only_real_time)
    # Everything keeps its place around the one section measured.
    order = ["## Speed\n", "## Speed: how it was reached", "## Real time", "## make test"]
    assert [got.index(h) for h in order] == sorted(got.index(h) for h in order)
    assert "| old | table |" in got and "old figures" not in got


def test_one_section_replaced_in_place(tmp_path):
    doc = tmp_path / "BENCHMARKS.md"
    doc.write_text(OLD)
    bench_doc.replace_one(["## Real time", "", "figures of today"], doc)
    text = doc.read_text()
    assert "figures of today" in text and "old figures" not in text
    assert text.index("## Real time") < text.index("## make test")
    assert "Three rounds, written by hand." in text
    bench_doc.replace_one(["## New bench", "", "x"], doc)
    assert doc.read_text().endswith("## New bench\n\nx\n")


def test_the_project_document_keeps_its_written_sections_through_a_benchmark_run():
    doc = Path(__file__).resolve().parents[1] / "docs" / "BENCHMARKS.md"
    text = doc.read_text()
    written = [bench_doc.split(text)[i] for i in range(1, len(bench_doc.split(text)))]
    # What `make bench` measures (tools/bench.py, bench_realtime.py, bench_logs.py) by heading.
    measured_headings = {
        "## Ratios first", "## Accuracy and cost in estimate-only runs",
        "## The paper's figures 4-6: translation from points, lines, both (office_loop, estimate only)",
        "## The harness: lockstep speed with the reference navigator (flying)",
        "## The harness in real time (hop scenario, 40 Hz)",
        "## Real recordings: every log x every navigator (replay-log, laser only)",
    }
    stand_in = [bench_doc.split(text)[0]] + [[h, "", "measured again"] for h in sorted(measured_headings)]
    merged = bench_doc.merge(text, stand_in)
    for s in written:
        if s[0] not in measured_headings:
            assert "\n".join(bench_doc._trimmed(s)) in merged, s[0]
