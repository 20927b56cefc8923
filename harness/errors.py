"""The harness's exit statuses and the error that maps to "bad usage".

Every command ends with one of these statuses; a `UsageError` (a bad argument, scenario, fault or
battery) is reported in one line and ends with `EXIT_USAGE`. After a signal the status is 128 plus
its number (harness/interrupt.py).
"""

from __future__ import annotations

EXIT_PASS, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """A bad argument, scenario or command: reported in one line, exit status 2."""
