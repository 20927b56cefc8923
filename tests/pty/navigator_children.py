"""Child programs standing in for a navigator on a pty slave (argv[1]), for the tests of
lockstep's gap holds and of the quiescence they rely on."""

# Reads whatever arrives and waits again: a navigator that settles.
READER = """
import os, select, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY)
while True:
    select.select([fd], [], [])
    os.read(fd, 4096)
"""

# Reads whatever arrives, works on it for a random while (busy: it runs, it does not sleep),
# answers with the bytes it read, and waits again.
ANSWERER = """
import os, random, select, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY)
random.seed(1)
while True:
    select.select([fd], [], [])
    data = os.read(fd, 4096)
    until = time.monotonic() + random.uniform(0.0, 0.01)
    while time.monotonic() < until:
        pass
    os.write(fd, b"<" + data + b">")
"""

# Reads without ever blocking: a navigator that never settles.
SPINNER = """
import os, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
while True:
    try:
        os.read(fd, 4096)
    except BlockingIOError:
        pass
"""
