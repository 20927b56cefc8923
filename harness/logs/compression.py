"""Compressed logs (`foo.log.gz`, `foo.bag.bz2`: the form public CARMEN data ships in): the
format named by the suffix under the compression suffix, else by the first decompressed bytes,
and the file decompressed once into a temporary directory for the format's reader (the bag and
MCAP readers seek, so they need a real file)."""

from __future__ import annotations

import bz2
import gzip
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from harness.logs.model import LogError

OPENERS = {".gz": gzip.open, ".bz2": bz2.open}
KIND = {".gz": "gzip", ".bz2": "bzip2"}


def compression_of(path: Path) -> str | None:
    """".gz" or ".bz2" when the file name says it is compressed."""
    suffix = path.suffix.lower()
    return suffix if suffix in OPENERS else None


def inner_name(path: Path) -> str:
    """The file's name without its compression suffix: `foo.log.gz` -> `foo.log`."""
    return path.name[: -len(path.suffix)] if compression_of(path) else path.name


def _open(path: Path) -> IO[bytes]:
    return OPENERS[compression_of(path) or ""](path, "rb")  # type: ignore[return-value]


def _failed(path: Path, e: Exception) -> LogError:
    kind = KIND[compression_of(path) or ""]
    return LogError(f"{path}: not a readable {kind} file: {e or type(e).__name__}")


def head(path: Path, n: int = 16) -> bytes:
    """The first `n` decompressed bytes."""
    try:
        with _open(path) as f:
            return f.read(n)
    except (OSError, EOFError, ValueError) as e:
        raise _failed(path, e) from None


@contextmanager
def decompressed(path: Path) -> Iterator[Path]:
    """The decompressed file, named as the original without its compression suffix, removed
    when the block ends."""
    with tempfile.TemporaryDirectory(prefix="hil-log-") as tmp:
        out = Path(tmp) / inner_name(path)
        try:
            with _open(path) as src, open(out, "wb") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)
        except (OSError, EOFError, ValueError) as e:
            raise _failed(path, e) from None
        yield out
