"""``python -m motionrecon`` and the ``motionrecon`` command (``run``)."""

import os
import signal


def _early(signum, frame):
    """A signal before the command line's own handlers are in: nothing is written yet."""
    os._exit(130 if signum == signal.SIGINT else 143)


def run() -> int:
    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _early)
    from .cli import main

    return main()


if __name__ == "__main__":
    raise SystemExit(run())
