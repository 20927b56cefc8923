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


def timing(sim_s: float, wall_s: float | None) -> dict[str, float | None]:
    """A run's two clocks: simulated seconds flown, wall seconds it took (None: not measured,
    as for a report rebuilt from a recording), and how many simulated seconds per wall second."""
    ratio = sim_s / wall_s if wall_s else None
    return {"sim_s": round(sim_s, 3), "wall_s": None if wall_s is None else round(wall_s, 3),
            "sim_per_wall": None if ratio is None else round(ratio, 2)}


def write_junit(path: Path, verdict: Verdict, suite: str, sim_time_s: float,
                wall_s: float | None = None) -> None:
    """JUnit's `time` is wall seconds, as CI systems read it (0 when not measured); the simulated
    span and the wall seconds are properties too."""
    ts = ET.Element(
        "testsuite",
        name=suite,
        tests=str(len(verdict.lines)),
        failures=str(len(verdict.failures())),
        time=f"{(wall_s if wall_s is not None else 0.0):.3f}",
    )
    props = ET.SubElement(ts, "properties")
    for name, value in timing(sim_time_s, wall_s).items():
        if value is not None:
            ET.SubElement(props, "property", name=name.replace("sim_s", "sim_time_s"),
                          value=f"{value:.3f}" if name != "sim_per_wall" else f"{value:g}")
    for line in verdict.lines:
        case = ET.SubElement(ts, "testcase", classname=suite, name=line.criterion)
        if not line.passed:
            fail = ET.SubElement(
                case, "failure", message=f"{line.criterion}: {_fmt(line.measured)} not {line.bound}"
            )
            fail.text = line.detail
    ET.ElementTree(ts).write(path, encoding="utf-8", xml_declaration=True)


def write_markdown(path: Path, verdict: Verdict, title: str, files: dict[str, str],
                   clocks: dict[str, float | None] | None = None) -> None:
    lines = [f"# {title}", "", f"**Verdict: {'PASS' if verdict.passed else 'FAIL'}**", ""]
    if clocks is not None:
        wall = clocks.get("wall_s")
        lines += [f"Simulated {clocks['sim_s']:.1f} s in "
                  + (f"{wall:.1f} s of wall time ({clocks['sim_per_wall']:g}x)" if wall
                     else "an unmeasured wall time (rebuilt from a recording)"), ""]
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
