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
    from .cli import Terminated, main

    try:
        return main()
    except KeyboardInterrupt:  # a signal while main() put the handlers back, after its work
        return 130
    except Terminated:
        return 143


if __name__ == "__main__":
    raise SystemExit(run())
