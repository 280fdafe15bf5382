"""``python -m motionrecon`` and the ``motionrecon`` command (``run``)."""

import os
import signal
import sys

#: Commands that exit the ordinary way, with the interpreter's teardown; every other command
#: skips it (``_finish``). ``batch``: its Dask cluster and worker processes are Python objects
#: whose clean-up may still run at exit.
_ORDINARY_EXIT = frozenset({"batch"})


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
    # (The top level has only --help and --version, which exit inside main(): once it returns,
    # the first argument is the command.) A profiler or a coverage tracer writes its results
    # at exit: then the ordinary exit too.
    if (len(sys.argv) > 1 and sys.argv[1] in _ORDINARY_EXIT) or sys.gettrace() or sys.getprofile():
        return code
    _finish(int(code or 0))


def _finish(code: int):  # (never returns; typing's NoReturn would cost every start its import)
    """Exit now with ``code``, once what was printed is out: every file the command wrote is
    closed (or switched in) by then, and freeing the process's numpy and core objects one by one
    took ~20 ms of a 0.25 s reconstruction (docs/cli.md). SIGINT and SIGTERM wait meanwhile, so
    that a signal cannot cut the flush short (they are dropped at the exit)."""
    from .cli import EXIT_BROKEN_PIPE

    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        if sys.stdout is not None:
            sys.stdout.flush()
    except BrokenPipeError:  # the reader went away after the command's last line
        code = code or EXIT_BROKEN_PIPE
    except (OSError, ValueError):  # (120 when what was printed could not be written, as Python's)
        code = code or 120
    try:
        if sys.stderr is not None:
            sys.stderr.flush()
    except (OSError, ValueError):
        pass
    os._exit(code)


if __name__ == "__main__":
    raise SystemExit(run())
