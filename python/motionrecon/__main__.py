"""``python -m motionrecon`` and the ``motionrecon`` command (``run``)."""

import os
import signal
import sys

#: Commands that end by skipping the interpreter's teardown (``_finish``): all but ``batch``,
#: whose Dask cluster and its worker processes are Python objects that atexit may still need.
_SLOW_EXIT = frozenset({"batch"})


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
        code = main()
    except KeyboardInterrupt:  # a signal while main() put the handlers back, after its work
        return 130
    except Terminated:
        return 143
    if len(sys.argv) > 1 and sys.argv[1] in _SLOW_EXIT:
        return code
    return _finish(int(code or 0))


def _finish(code: int) -> int:
    """Exit now with ``code``, once what was printed is out: every file the command wrote is
    closed (or renamed in) by then, and freeing the process's numpy and core objects one by one
    would be ~20 ms of a 0.25 s reconstruction (docs/cli.md, "Speed")."""
    from .cli import EXIT_BROKEN_PIPE

    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away after the command's last line
        code = code or EXIT_BROKEN_PIPE
    except OSError:  # (as Python's own exit: 120 when what was printed could not be written)
        code = code or 120
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(code)


if __name__ == "__main__":
    raise SystemExit(run())
