"""``python -m motionrecon`` and the ``motionrecon`` command (``run``)."""

import os
import signal


def _early(signum, frame):
    """A signal before the command line's own handlers are in: nothing is written yet."""
    os._exit(130 if signum == signal.SIGINT else 143)


def run() -> int:
    # numpy's OpenBLAS starts a thread per core when numpy is imported, ~20 ms of a command's
    # start on 2 cores (docs/cli.md). A command's numpy arrays are small and the C++ core has
    # threads of its own: one BLAS thread, unless the user's environment says otherwise.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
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
