"""Replays tests/vectors/*.txt through a real pty: the bytes a client sends and the lines the
device must answer (format in the header of tests/vectors/utm30lx_info.txt)."""

from __future__ import annotations

import codecs
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from emulators.scip.codec import parse_reply

VECTORS = sorted((Path(__file__).parent.parent / "vectors").glob("*.txt"))


@dataclass
class Step:
    send: bytes
    expect: list[tuple[str, str]] = field(default_factory=list)  # ("exact" | "regex", text)


@dataclass
class Vector:
    model: str = "UTM-30LX"
    instant: bool = True
    steps: list[Step] = field(default_factory=list)


def load(path: Path) -> Vector:
    v = Vector()
    for n, raw in enumerate(path.read_text(encoding="latin-1").splitlines(), 1):
        if not raw or raw.startswith("#"):
            continue
        if raw.startswith("@model "):
            v.model = raw[7:].strip()
        elif raw == "@faithful":
            v.instant = False
        elif raw.startswith(">x "):
            v.steps.append(Step(codecs.decode(raw[3:], "unicode_escape").encode("latin-1")))
        elif raw == ">" or raw.startswith("> "):
            v.steps.append(Step(raw[2:].encode("latin-1") + b"\n"))
        elif raw.startswith("<? "):
            v.steps[-1].expect.append(("regex", raw[3:]))
        elif raw == "<" or raw.startswith("< "):
            v.steps[-1].expect.append(("exact", raw[2:]))
        else:
            raise ValueError(f"{path.name}:{n}: cannot read {raw!r}")
    return v


@pytest.mark.parametrize("paced", [False, True], ids=["loop", "emitter"])
@pytest.mark.parametrize("path", VECTORS, ids=lambda p: p.stem)
def test_vector(scip, client, path, paced):
    v = load(path)
    dev, _ = scip(v.model, instant=v.instant, paced=paced)
    c = client(dev.port.path)
    message: list[bytes] = []
    for step in v.steps:
        c.send(step.send)
        for kind, text in step.expect:
            line = c.read_line()
            want = text.encode("latin-1")
            if kind == "exact":
                assert line == want, f"after {step.send!r}: {line!r} != {want!r}"
            else:
                assert re.fullmatch(want, line, re.S), f"after {step.send!r}: {line!r} !~ {text}"
            message.append(line)
            if not line and len(message) > 1:
                if len(message[1]) == 3:  # SCIP 2.0: every sum must hold
                    parse_reply(b"\n".join(message) + b"\n")
                message = []
    assert c.silent_for(0.05), "the device sent more than the vector expects"


def test_vectors_exist():
    assert len(VECTORS) >= 5
