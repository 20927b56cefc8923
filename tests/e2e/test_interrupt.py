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


def test_the_exit_status_is_128_plus_the_first_signal(monkeypatch):
    monkeypatch.setattr(interrupt, "_requested", False)
    monkeypatch.setattr(interrupt, "_signum", None)
    assert interrupt.exit_status() == 130
    with interrupt.driving():
        interrupt.on_signal(signal.SIGTERM, None)
        interrupt.on_signal(signal.SIGINT, None)
    assert interrupt.exit_status() == 143 and interrupt.description() == "SIGTERM"


def test_a_worker_in_flight_only_records_the_request(monkeypatch):
    import os

    monkeypatch.setattr(interrupt, "_requested", False)
    monkeypatch.setattr(interrupt, "_signum", None)
    monkeypatch.setattr(interrupt, "_battery", os.getppid())  # its battery is alive
    with interrupt.flying():
        interrupt.on_worker_signal(signal.SIGTERM, None)  # neither raises nor exits
    assert interrupt.requested()
    interrupt.on_worker_signal(signal.SIGTERM, None)  # idle: the battery ends it, not the handler
