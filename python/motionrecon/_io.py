"""Private file helpers."""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path


def package_data():
    """The package's data folder (profiles, joint maps, the demo's clips): beside this file in an
    installed package; through importlib.resources otherwise (it costs ~2 ms of imports, which
    every command line run would pay)."""
    here = Path(__file__).resolve().parent / "data"
    if here.is_dir():
        return here
    from importlib import resources

    return resources.files("motionrecon") / "data"


def atomic_write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename,
    so that readers see the old file or the whole new one; permissions follow the umask."""
    from ._swap import _held, clean_stale, staging_name

    folder = os.path.dirname(os.path.abspath(path))
    name = os.path.basename(path)
    clean_stale(Path(folder), name)  # what a killed run left for this file
    with _held():  # (a signal between the creation and the try would leave it)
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


#: The frame rates a video may have (frames per second).
MIN_FPS, MAX_FPS = 0.1, 10000.0
#: A feature this many image sizes outside the image, or with a confidence above MAX_CONFIDENCE
#: (confidences are weights, usually 0 to 1), is no detection.
MAX_OUTSIDE_SIZES = 10.0
MAX_CONFIDENCE = 100.0
#: Most points a features file may name (a detector has a few dozen), and the length of a name.
MAX_FEATURE_POINTS = 1000
MAX_NAME_CHARS = 256


#: Unicode's direction overrides and isolates: they reorder how a terminal shows a line.
_BIDI = frozenset(range(0x202A, 0x202F)) | frozenset(range(0x2066, 0x206A))


def _garbles_a_line(code: int) -> bool:
    """A control character (C0, DEL, C1) or a direction override: no part of a name or a message."""
    return code < 32 or 127 <= code < 160 or code in _BIDI


def name_problem(name: str) -> str | None:
    """What is wrong with ``name`` as a joint, point or group name, or None: 1 to MAX_NAME_CHARS
    characters, no control characters, no lone surrogates (JSON's \\ud800 escapes)."""
    if not name:
        return "a name must not be empty"
    if len(name) > MAX_NAME_CHARS:
        return f"a name of {len(name)} characters; at most {MAX_NAME_CHARS}"
    for ch in name:
        o = ord(ch)
        if _garbles_a_line(o):
            return "a name must not hold control characters (NUL, tabs, line ends, direction overrides)"
        if 0xD800 <= o <= 0xDFFF:
            return "a name must be text (a lone surrogate escape \\ud800-\\udfff is none)"
    return None


def safe_text(text: str, limit: int = 60) -> str:
    """``text`` fit for a one-line message on any terminal: control characters and lone
    surrogates escaped, at most ``limit`` characters."""
    out = text.encode("utf-8", "backslashreplace").decode("utf-8")
    out = "".join(f"\\u{ord(c):04x}" if _garbles_a_line(ord(c)) else c for c in out)
    return out if len(out) <= limit else out[:limit] + "..."


def is_json_number(v: object) -> bool:
    """A JSON number that is a finite float (not a bool, not an integer too large for a float)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


#: Limits of the JSON motionrecon reads (every file it reads is a list of frames or a flat
#: object of them): nesting, the digits of one integer, and the file's size.
MAX_JSON_DEPTH = 64
MAX_INT_DIGITS = 20
MAX_JSON_BYTES = 2 << 30


class _JsonLimit(Exception):
    pass


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise _JsonLimit(f"an integer of {len(text.lstrip('-'))} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _constant(name: str) -> float:
    raise _JsonLimit(f"{name} is not a number JSON allows (write a finite number, or null where a value is "
                     "missing)")


_BRACKETS = re.compile(r'"(?:[^"\\]|\\.)*"?|[\[\]{}]')


def _depth(text: str) -> int:
    """The deepest nesting of brackets outside strings (linear; before the recursive parser).
    The regular expression skips whole strings, so only brackets and strings are visited."""
    depth = deepest = 0
    for m in _BRACKETS.finditer(text):
        ch = m.group()[0]
        if ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_JSON_DEPTH:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


def _float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise _JsonLimit(f"the number {text[:30]} is beyond a double's range (at most about 1.8e308)")
    return v


def parse_json(text: str, where: str, what: str) -> object:
    """Parse JSON text of ``where`` (a file or a description): errors name it, the line and the
    column (and say when the text stops inside a value), and the limits above hold (NaN and
    Infinity are refused: every value must be finite)."""
    from .errors import FileFormatError

    if _depth(text) > MAX_JSON_DEPTH:
        raise FileFormatError(f"{where}: nested more than {MAX_JSON_DEPTH} deep; a {what} is a flat JSON "
                              "object or list", path=where)
    try:
        return json.loads(text, parse_int=_int, parse_float=_float, parse_constant=_constant)
    except json.JSONDecodeError as e:
        # Cut short (a copy or a write that stopped): the error is at the text's end, or, for an
        # unterminated string, where it starts, and for a number or literal cut in two, where
        # its rest begins.
        tail = text[e.pos:].strip()
        ends = (not tail or e.msg.startswith("Unterminated string")
                or (len(tail) <= 4 and all(c.isalnum() or c in ".+-" for c in tail)))
        cut = "; the file ends there: it looks cut short, so write or copy it again" if ends else ""
        raise FileFormatError(f"{where}:{e.lineno}:{e.colno}: not valid JSON ({e.msg}){cut}", path=where,
                              line=e.lineno) from None
    except _JsonLimit as e:
        raise FileFormatError(f"{where}: {e}", path=where) from None
    except RecursionError:  # cannot happen below MAX_JSON_DEPTH; kept as a clean error
        raise FileFormatError(f"{where}: nested too deep for a {what}", path=where) from None


def read_json(path: str, what: str) -> object:
    """Parse a JSON file; errors name the file (and the line) and say what it should be."""
    from .errors import FileFormatError

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read(MAX_JSON_BYTES + 1)  # (a pipe or a device says no size: read at most this)
        if len(text) > MAX_JSON_BYTES:
            raise FileFormatError(f"{path}: more than a {what} can be ({MAX_JSON_BYTES >> 30} GiB at most); "
                                  "cut it into parts", path=path)
    except OSError as e:
        raise FileFormatError(f"{path}: cannot read the {what} ({e.strerror})", path=path) from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not UTF-8 text; a {what} is JSON", path=path) from None
    return parse_json(text, path, what)
