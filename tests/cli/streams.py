"""Reading a child process's output with a deadline (never a fixed sleep)."""

import selectors
import time


def read_line(stream, timeout: float, what: str = "heli view --web") -> str:
    """The next line of ``stream``, or TimeoutError after ``timeout`` seconds without one."""
    selector = selectors.DefaultSelector()
    selector.register(stream, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if selector.select(timeout=deadline - time.monotonic()):
            return stream.readline()
    raise TimeoutError(f"no line from {what}")
