"""Strict reading of TOML tables: every key checked for type, unknown keys rejected.

A `Table` wraps one TOML table with its file and key path, so that every error says where it
is (`office.toml: wall[2].points: ...`), what was found and what was expected.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

_MISSING = object()


class Table:
    """A TOML table being read: take keys with `get*`, then call `done()` to reject the rest."""

    def __init__(self, data: dict[str, Any], file: str, path: str, error: type[Exception]) -> None:
        self.data = data
        self.file = file
        self.path = path
        self.error = error
        self.used: set[str] = set()

    def where(self, key: str | None = None) -> str:
        """`file: path.key` for messages."""
        parts = [p for p in (self.path, key) if p]
        return f"{self.file}: {'.'.join(parts) or '(top level)'}"

    def fail(self, key: str | None, message: str) -> Exception:
        """An error at `key` (raise it)."""
        return self.error(f"{self.where(key)}: {message}")

    def has(self, key: str) -> bool:
        """Whether `key` is present."""
        return key in self.data

    def get(self, key: str, kinds: type | tuple[type, ...], default: Any = _MISSING,
            expected: str | None = None) -> Any:
        """The value at `key`, which must be one of `kinds` (a missing key takes `default`)."""
        self.used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.fail(key, f"missing; expected {expected or _kind_name(kinds)}")
            return default
        value = self.data[key]
        ok = isinstance(value, kinds) and not (isinstance(value, bool) and bool not in _tuple(kinds))
        if not ok:
            raise self.fail(key, f"found {_show(value)}, expected {expected or _kind_name(kinds)}")
        return value

    def number(self, key: str, default: Any = _MISSING, *, min_value: float | None = None,
               max_value: float | None = None, positive: bool = False) -> float:
        """A number (int or float) at `key`, optionally bounded."""
        value = self.get(key, (int, float), default, "a number")
        if value is None:
            return value
        value = float(value)
        if positive and not value > 0:
            raise self.fail(key, f"found {value:g}, expected a number > 0")
        if min_value is not None and value < min_value:
            raise self.fail(key, f"found {value:g}, expected a number >= {min_value:g}")
        if max_value is not None and value > max_value:
            raise self.fail(key, f"found {value:g}, expected a number <= {max_value:g}")
        return value

    def string(self, key: str, default: Any = _MISSING, choices: tuple[str, ...] | None = None) -> str:
        """A string at `key`, optionally one of `choices`."""
        value = self.get(key, str, default, "a string")
        if choices is not None and value is not None and value not in choices:
            raise self.fail(key, f"found {value!r}, expected one of {', '.join(choices)}")
        return value

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        """A boolean at `key`."""
        return self.get(key, bool, default, "true or false")

    def vector(self, key: str, n: int, default: Any = _MISSING) -> tuple[float, ...]:
        """A list of exactly `n` numbers at `key`."""
        value = self.get(key, list, default, f"a list of {n} numbers")
        if value is None:
            return value
        value = list(value)
        if len(value) != n or not all(_is_num(v) for v in value):
            raise self.fail(key, f"found {_show(value)}, expected a list of {n} numbers")
        return tuple(float(v) for v in value)

    def table(self, key: str, required: bool = False) -> Table:
        """The sub-table at `key` (empty if absent and not required)."""
        value = self.get(key, dict, _MISSING if required else {}, "a table")
        return Table(value, self.file, _join(self.path, key), self.error)

    def tables(self, key: str, required: bool = False) -> list[Table]:
        """The array of tables at `key` (`[[key]]`), empty if absent and not required."""
        value = self.get(key, list, _MISSING if required else [], "an array of tables")
        out = []
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                raise self.fail(f"{key}[{i}]", f"found {_show(item)}, expected a table")
            out.append(Table(item, self.file, f"{_join(self.path, key)}[{i}]", self.error))
        return out

    def done(self) -> None:
        """Reject any key not taken."""
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            known = ", ".join(sorted(self.used)) or "none"
            raise self.fail(unknown[0], f"unknown key; known keys here: {known}")


def load_toml(path: str | Path, error: type[Exception]) -> Table:
    """The top-level table of the TOML file at `path`."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    return Table(data, str(path), "", error)


def _join(a: str, b: str) -> str:
    return f"{a}.{b}" if a else b


def _tuple(kinds: type | tuple[type, ...]) -> tuple[type, ...]:
    return kinds if isinstance(kinds, tuple) else (kinds,)


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _kind_name(kinds: type | tuple[type, ...]) -> str:
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false",
             list: "a list", dict: "a table"}
    return " or ".join(names.get(k, k.__name__) for k in _tuple(kinds))


def _show(value: object) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"
