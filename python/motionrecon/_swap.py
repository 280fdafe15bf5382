"""A result folder that appears whole or not at all.

The new result is built in a staging folder beside the target (same parent, so the same
filesystem) and switched in by two renames of folders: the previous result out of the way,
the new one in; then the previous one is removed. SIGINT and SIGTERM are held off during the
two renames (``holding``), so an interrupted run leaves the previous result or the new one; a
SIGKILL between them (a window of microseconds) leaves the previous result under its staging
name, and the next run beside it puts it back before anything else. Staging folders and
temporary files of runs that are gone (their process id is in the name) are removed by the
next run in the same folder.

Files in the previous folder that no motionrecon command wrote (the user's own) are carried
into the new one by hard links (a copy where the filesystem has none), and one saved while the
switch runs is moved across after it; files derived from the previous result (an overlay
video, a 3D view) are not: they would not belong to the new one. The new folder gets the
previous one's mode and group. The current folder (or one holding it) cannot be the target.
*Left out*: liveness is judged by process id alone (a reused id keeps a stale entry until that
process ends; runs in other pid namespaces sharing the folder are not told apart).
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

from .errors import InvalidArgumentError

# (shutil and tempfile are imported where they are used: `motionrecon --help` and every command's
# start-up import this module, and do not need them.)

#: Staging folders and temporary files: ``.motionrecon-<target>.<pid>.<kind>.<random>``.
PREFIX = ".motionrecon-"
_NAME = re.compile(r"^\.motionrecon-(?P<target>.*)\.(?P<pid>\d+)\.(?P<kind>new|old|tmp)\.[^.]+$")


def staging_name(target: str, kind: str) -> str:
    """The prefix of a staging entry for ``target`` (``tempfile`` adds the random part)."""
    return f"{PREFIX}{target}.{os.getpid()}.{kind}."


def _entries(folder: Path) -> list[os.DirEntry]:
    with os.scandir(folder) as it:
        return list(it)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError, ValueError):  # gone, or no pid at all
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def clean_stale(parent: Path, target: str | None = None) -> None:
    """Remove what runs that are gone left in ``parent`` (for ``target``, or for any target);
    a previous result a killed run had moved aside is put back first when the target is missing."""
    import shutil
    try:
        entries = _entries(parent)
    except OSError:
        return
    for e in entries:
        m = _NAME.match(e.name)
        if not m or (target is not None and m["target"] != target) or _alive(int(m["pid"])):
            continue
        path = Path(e.path)
        dest = parent / m["target"]
        with contextlib.suppress(OSError):
            if m["kind"] == "old" and not dest.exists() and not dest.is_symlink():
                os.rename(path, dest)  # the killed run's previous result, back where it was
            elif m["kind"] == "old" and e.is_dir(follow_symlinks=False):
                _merge_aside(path, dest, ())  # the target came back meanwhile: lose nothing of the user's
            elif e.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                os.unlink(path)


def real_target(out: Path) -> Path:
    """Where the folder really is: a symlinked --out is switched at its target, so that the
    link keeps pointing at the result."""
    return Path(os.path.realpath(out)) if out.is_symlink() else Path(os.path.abspath(out))


def check_target(out: Path, own: Sequence[str]) -> None:
    """Raise, before any work, unless a result folder can be switched in at ``out``."""
    import tempfile
    target = real_target(out)
    if target.exists():
        if not target.is_dir():
            raise InvalidArgumentError(f"--out {out}: exists and is not a folder; give a folder (it is "
                                       "created if needed)")
        if os.path.ismount(target):
            raise InvalidArgumentError(f"--out {out}: is a mount point, and a result folder is switched in "
                                       f"whole by renaming; give a folder inside it (e.g. {out / 'result'})")
        for e in _entries(target):
            if e.name in own:
                if not e.is_file(follow_symlinks=False):
                    raise InvalidArgumentError(f"--out {out}: {e.path} exists and is not a regular file; "
                                               "remove it or choose another folder")
            elif not (e.is_file(follow_symlinks=False) or e.is_symlink()):
                raise InvalidArgumentError(f"--out {out}: holds {e.path}, which is not a file; a result "
                                           "folder is replaced whole, so give a folder of files only, or "
                                           "another folder")
    parent = target.parent
    while not parent.exists():
        parent = parent.parent
    problem = None
    if not os.access(parent, os.W_OK | os.X_OK):
        problem = "is not writable"
    else:
        try:  # what access() cannot tell: /proc, a read-only mount, a full disk's inodes
            with _held():  # (a signal between the two calls would leave the probe)
                os.rmdir(tempfile.mkdtemp(prefix=staging_name(target.name, "tmp"), dir=parent))
        except OSError as e:
            problem = f"cannot hold a new folder ({e.strerror})"
    if problem:
        raise InvalidArgumentError(f"--out {out}: the result is built beside it and renamed into place, and "
                                   f"{parent} {problem}; choose a folder in a writable place")


def _merge_aside(aside: Path, target: Path, drop: Sequence[str]) -> None:
    """Empty the previous result's folder ``aside`` after the switch: the names in ``drop``
    (the new result's and those derived from the old one) and entries the new folder already
    has (carried by hard link, or newer) go; anything else (a file the user saved meanwhile)
    moves into ``target``. ``aside`` is removed when empty."""
    import shutil
    for e in _entries(aside):
        here = target / e.name
        if e.name in drop or here.exists() or here.is_symlink():
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    os.unlink(e.path)
        else:
            with contextlib.suppress(OSError):
                os.rename(e.path, here)
    with contextlib.suppress(OSError):
        os.rmdir(aside)


def _copy_mode(source: Path, dest: Path) -> None:
    """``dest`` (a mkdtemp folder, mode 0700) with the previous folder's mode and group, or the
    umask's mode for a new folder."""
    try:
        st = os.stat(source)
        os.chmod(dest, st.st_mode & 0o7777)
        with contextlib.suppress(OSError):
            os.chown(dest, -1, st.st_gid)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(dest, 0o777 & ~umask)


_holding: list[bool] = []


def holding() -> bool:
    """True while a folder switch is under way: the CLI's signal handlers then wait (a signal
    handler runs in the main thread between any two statements, whichever thread the signal
    came to, so masking it in the main thread would not hold it off)."""
    return bool(_holding)


@contextlib.contextmanager
def _held() -> Iterator[None]:
    _holding.append(True)
    try:
        yield
    finally:
        _holding.pop()


@contextlib.contextmanager
def result_folder(out: Path, own: Sequence[str], derived: Sequence[str]) -> Iterator[Path]:
    """Yield a staging folder; when the block ends normally, it becomes ``out`` (module doc).
    ``own``: the names the block writes; ``derived``: names made from a previous result, dropped."""
    import shutil
    import tempfile
    check_target(out, own)
    target = real_target(out)
    here = Path(os.path.abspath(os.getcwd()))
    if here == target or target in here.parents:
        raise InvalidArgumentError(f"--out {out}: is the current folder or holds it, and a result folder is "
                                   "replaced whole; give a folder of its own (e.g. result/)")
    parent = target.parent
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale(parent, target.name)
    with _held():  # (a signal between the creation and the try would leave it)
        staging = Path(tempfile.mkdtemp(prefix=staging_name(target.name, "new"), dir=parent))
    try:
        yield staging
        check_target(out, own)  # the folder may have changed while the result was computed
        if target.exists():
            for e in _entries(target):  # the user's own files come along
                if e.name in own or e.name in derived or (staging / e.name).exists():
                    continue
                dest = staging / e.name
                if e.is_symlink():
                    os.symlink(os.readlink(e.path), dest)
                else:
                    try:
                        os.link(e.path, dest)
                    except OSError:
                        shutil.copy2(e.path, dest)
        _copy_mode(target, staging)
        with _held():
            if target.exists():
                aside = Path(tempfile.mkdtemp(prefix=staging_name(target.name, "old"), dir=parent))
                try:
                    os.rename(target, aside)  # replaces the empty folder mkdtemp made
                    os.rename(staging, target)
                except BaseException:
                    if not target.exists():
                        os.rename(aside, target)  # the second rename did not run: the previous result back
                    raise
                finally:
                    if target.exists():
                        _merge_aside(aside, target, tuple(own) + tuple(derived))
            else:
                os.rename(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
