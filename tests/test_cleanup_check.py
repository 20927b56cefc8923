"""The clean-up check (tests/conftest.py) fails a test that leaks, and passes one that does not."""

from pathlib import Path

pytest_plugins = ["pytester"]

CONFTEST = (Path(__file__).parent / "conftest.py").read_text()


def _run(pytester, monkeypatch, body: str):
    pytester.makeconftest(CONFTEST)
    pytester.makepyfile(test_leak=body)
    monkeypatch.setenv("HIL_LEFTOVER_SETTLE_S", "0.2")
    return pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")


def test_a_leaked_pty_child_and_temp_dir_fail_the_test(pytester, monkeypatch):
    r = _run(pytester, monkeypatch, (
        "import atexit, os, shutil, subprocess, sys, tempfile\n"
        "kept = []\n"
        "# What the tests leak is ended when this inner session exits, after it has reported.\n"
        "atexit.register(lambda: [k.kill() if hasattr(k, 'kill') else shutil.rmtree(k, True)\n"
        "                         for k in kept if not isinstance(k, tuple)])\n"
        "def test_pty():\n"
        "    kept.append(os.openpty())\n"
        "def test_child():\n"
        "    kept.append(subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']))\n"
        "def test_dir():\n"
        "    kept.append(tempfile.mkdtemp(prefix='hil-'))\n"
    ))
    r.stdout.fnmatch_lines(["*test_pty* left behind: open descriptor*/dev/pt*",
                            "*test_child* left behind: child process*sleep(60)*",
                            "*test_dir* left behind: temporary directory*hil-*"])
    assert r.ret == 1


def test_a_clean_test_passes(pytester, monkeypatch):
    r = _run(pytester, monkeypatch, (
        "import os, subprocess, sys, tempfile, shutil\n"
        "def test_clean():\n"
        "    a, b = os.openpty(); os.close(a); os.close(b)\n"
        "    subprocess.run([sys.executable, '-c', 'pass'], check=True)\n"
        "    shutil.rmtree(tempfile.mkdtemp(prefix='hil-'))\n"
    ))
    assert r.ret == 0, r.stdout.str()
