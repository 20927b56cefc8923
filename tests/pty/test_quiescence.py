"""Settled means settled: once `NavigatorTree.settled` says a process has taken in what was written
to it and waits, its answer is already there to read; a process that never blocks never settles;
a process that does not hold the port cannot be looked at."""

import os
import subprocess
import sys
import time

import pytest
from navigator_children import ANSWERER, SPINNER

from emulators.pty import PtyPort
from harness.quiescence import NavigatorTree, Unobservable


def _settle(tree: NavigatorTree, port: PtyPort, wall_s: float = 5.0) -> bytes:
    """Read what the child sends, as the harness does during a hold, until it has settled."""
    got = b""
    deadline = time.monotonic() + wall_s
    while not tree.settled([port]):
        assert time.monotonic() < deadline, "never settled"
        try:
            got += os.read(port.master_fd, 4096)
        except BlockingIOError:
            pass
    return got


@pytest.fixture
def port(tmp_path):
    p = PtyPort(tmp_path / "tty0")
    yield p
    p.close()


def _child(script: str, port: PtyPort) -> subprocess.Popen:
    child = subprocess.Popen([sys.executable, "-c", script, port.path])
    deadline = time.monotonic() + 5.0
    while not port.connected:
        assert time.monotonic() < deadline, "the child never opened the port"
        port.poll_connection(0.0)
    return child


def test_once_settled_the_answer_to_every_write_is_already_readable(port):
    child = _child(ANSWERER, port)
    tree = NavigatorTree(child.pid)
    try:
        tree.check([port])
        assert _settle(tree, port) == b""
        for i in range(30):
            msg = b"m%d" % i
            os.write(port.master_fd, msg)
            # Settled only once the child has read the message, worked on it, answered and
            # waits again, and its whole answer has been read on this side: never before.
            assert _settle(tree, port) == b"<" + msg + b">"
    finally:
        child.kill()
        child.wait()
        tree.close()


def test_a_process_that_never_blocks_never_settles(port):
    child = _child(SPINNER, port)
    tree = NavigatorTree(child.pid)
    try:
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline:
            assert not tree.settled([port])
    finally:
        child.kill()
        child.wait()
        tree.close()


def test_a_port_held_by_no_process_of_the_tree_cannot_be_looked_at(port, tmp_path):
    holder = _child(ANSWERER, port)  # holds the port, but is not in the tree looked at
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    tree = NavigatorTree(other.pid)
    try:
        with pytest.raises(Unobservable, match="no process started by the harness holds"):
            tree.check([port])
    finally:
        for p in (holder, other):
            p.kill()
            p.wait()
        tree.close()


def test_a_tree_that_has_ended_is_settled(port):
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    tree = NavigatorTree(child.pid)
    assert tree.settled([port])
    tree.close()
