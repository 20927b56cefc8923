"""While a session drives a navigator, Ctrl-C only asks the drive loop to stop, at a point of its
own choosing; an exception raised from the handler could land inside `Popen.poll`'s lock and
hang the clean-up for ever (found by `make soak`)."""

import signal

import pytest

from harness import interrupt


def test_a_signal_while_driving_is_a_request_and_otherwise_an_interrupt(monkeypatch):
    monkeypatch.setattr(interrupt, "_requested", False)
    with interrupt.driving():
        interrupt.on_signal(signal.SIGINT, None)  # no exception here
    assert interrupt.requested()
    with pytest.raises(KeyboardInterrupt):
        interrupt.on_signal(signal.SIGINT, None)
