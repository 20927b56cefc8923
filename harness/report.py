"""Writing a verdict down: the terminal table, report.md, junit.xml, metrics.json, the TUM files."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

from harness.judge import Verdict


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.4g}"
    return str(v)


def table(verdict: Verdict, title: str) -> str:
    rows = [("criterion", "measured", "bound", "result")]
    for line in verdict.lines:
        result = "PASS" if line.passed else "FAIL"
        if line.detail:
            result += f"  ({line.detail})"
        rows.append((line.criterion, _fmt(line.measured), line.bound, result))
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    out = [title]
    for r in rows:
        out.append("  " + "  ".join(r[i].ljust(widths[i]) for i in range(3)) + "  " + r[3])
    out.append(f"  verdict: {'PASS' if verdict.passed else 'FAIL'}")
    return "\n".join(out)


def _json_safe(x: object) -> object:
    if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
        return str(x)
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def write_metrics(path: Path, verdict: Verdict, extra: dict) -> None:
    doc = {"passed": verdict.passed, "metrics": verdict.metrics, **extra}
    path.write_text(json.dumps(_json_safe(doc), indent=2, sort_keys=True) + "\n")


def write_junit(path: Path, verdict: Verdict, suite: str, sim_time_s: float,
                wall_s: float | None = None) -> None:
    """JUnit's `time` is wall seconds, as CI systems read it; the simulated span is a property."""
    ts = ET.Element(
        "testsuite",
        name=suite,
        tests=str(len(verdict.lines)),
        failures=str(len(verdict.failures())),
        time=f"{(wall_s if wall_s is not None else 0.0):.3f}",
    )
    props = ET.SubElement(ts, "properties")
    ET.SubElement(props, "property", name="sim_time_s", value=f"{sim_time_s:.3f}")
    for line in verdict.lines:
        case = ET.SubElement(ts, "testcase", classname=suite, name=line.criterion)
        if not line.passed:
            fail = ET.SubElement(
                case, "failure", message=f"{line.criterion}: {_fmt(line.measured)} not {line.bound}"
            )
            fail.text = line.detail
    ET.ElementTree(ts).write(path, encoding="utf-8", xml_declaration=True)


def write_markdown(path: Path, verdict: Verdict, title: str, files: dict[str, str]) -> None:
    lines = [f"# {title}", "", f"**Verdict: {'PASS' if verdict.passed else 'FAIL'}**", ""]
    lines += ["| criterion | measured | bound | result |", "|---|---|---|---|"]
    for x in verdict.lines:
        res = ("PASS" if x.passed else "FAIL") + (f" ({x.detail})" if x.detail else "")
        lines.append(f"| {x.criterion} | {_fmt(x.measured)} | {x.bound} | {res} |")
    lines += ["", "## Metrics", "", "| metric | value |", "|---|---|"]
    for k, v in sorted(verdict.metrics.items()):
        lines.append(f"| {k} | {_fmt(v)} |")
    lines += ["", "## Files", ""]
    lines += [f"- {k}: `{v}`" for k, v in files.items()]
    path.write_text("\n".join(lines) + "\n")
