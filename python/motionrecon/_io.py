"""Private file helpers."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path


def atomic_write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename,
    so that readers see the old file or the whole new one; permissions follow the umask."""
    from ._swap import clean_stale, staging_name

    folder = os.path.dirname(os.path.abspath(path))
    name = os.path.basename(path)
    clean_stale(Path(folder), name)  # what a killed run left for this file
    fd, tmp = tempfile.mkstemp(prefix=staging_name(name, "tmp"), dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def is_json_number(v: object) -> bool:
    """A JSON number that is a finite float (not a bool, not an integer too large for a float)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def read_json(path: str, what: str) -> object:
    """Parse a JSON file; errors name the file (and the line) and say what it should be."""
    from .errors import FileFormatError

    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise FileFormatError(f"{path}: cannot read the {what} ({e.strerror})", path=path) from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not UTF-8 text; a {what} is JSON", path=path) from None
    except json.JSONDecodeError as e:
        raise FileFormatError(f"{path}:{e.lineno}: not valid JSON ({e.msg})", path=path, line=e.lineno) from None
