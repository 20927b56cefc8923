"""Keep the machine busy, as a shared CI machine is: one process per core spinning with random
short sleeps, for as long as a command runs.

`python tools/load.py -- CMD ...` runs CMD under load and exits with its status;
`Load()` as a context manager does the same inside a test. Every spinner ends with its owner
(it polls its parent and exits when orphaned), so a killed test leaves none behind.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import random
import subprocess
import sys
import time


def _spin(seed: int, parent: int) -> None:
    rng = random.Random(seed)
    while os.getppid() == parent:
        end = time.perf_counter() + rng.uniform(0.002, 0.030)
        while time.perf_counter() < end:
            pass
        time.sleep(rng.uniform(0.0, 0.004))


class Load:
    """Busy processes on every core (or `procs`), started on enter and ended on exit."""

    def __init__(self, procs: int | None = None, seed: int = 1) -> None:
        self.procs = procs or os.cpu_count() or 2
        self.seed = seed
        self._ps: list[mp.Process] = []

    def __enter__(self) -> Load:
        ctx = mp.get_context("fork")
        for i in range(self.procs):
            p = ctx.Process(target=_spin, args=(self.seed + i, os.getpid()), daemon=True)
            p.start()
            self._ps.append(p)
        return self

    def __exit__(self, *exc: object) -> None:
        for p in self._ps:
            p.terminate()
        for p in self._ps:
            p.join(5)
            if p.is_alive():
                p.kill()
                p.join()
        self._ps.clear()


def main(argv: list[str]) -> int:
    if "--" in argv:
        argv = argv[argv.index("--") + 1:]
    if not argv:
        print("usage: python tools/load.py -- CMD [ARGS...]", file=sys.stderr)
        return 2
    with Load():
        return subprocess.call(argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
