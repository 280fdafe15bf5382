"""Many reconstructions at once on Dask distributed: ``motionrecon batch`` and :func:`run`.

A manifest (JSON or CSV, docs/batch.md) lists one job per row: the features, the keytimes or
none, the reference or the library, the per-job reconstruct options and the name of its result
folder. Every row is checked before any work starts; each job then runs on a Dask worker through
the same code as ``motionrecon reconstruct`` (``cli.reconstruct_folder``) and writes
``OUT/<name>/`` as that command does, plus ``batch.json`` (the hash of the job's input files and
options) in the same folder switch. A rerun skips the jobs whose folder is complete and whose
hash matches; ``force`` redoes them. A job that fails is recorded with its one-line error and the
others go on. At the end ``OUT/batch_summary.{csv,json,md}`` list every job.

Dask is the optional extra ``motionrecon[batch]``; it is imported only when a batch runs.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import hashlib
import io
import json
import logging
import math
import os
import re
import sys
import time
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .errors import MotionreconError

__all__ = ["Job", "JobResult", "MARK_FILE", "SUMMARY_FILES", "load_manifest", "make_jobs", "run"]

#: The file in every result folder of a batch: the job's hash and what it was made from.
MARK_FILE = "batch.json"
SUMMARY_FILES = ("batch_summary.csv", "batch_summary.json", "batch_summary.md")
#: A row's own fields; everything else of a row is in its options.
ROW_FIELDS = ("name", "features", "keytimes", "reference", "library", "options")
#: The reconstruct options a row may set (argparse's names; "-" and "_" both accepted). The
#: solver threads are the batch's --threads-per-worker, and the result folder is the name.
JOB_OPTIONS = ("start", "end", "reference_keytimes", "reference_range", "scale", "joint_map", "knot_spacing",
               "focal", "prior_weight", "loss", "output_fps", "actor_scale", "actor", "root", "bvh_unit",
               "no_figures", "mirror_reference", "mirrored")
#: The on/off options (true / false in a row); the mirror ones enter a job's hash only when on,
#: so that the jobs of earlier manifests keep theirs.
SWITCHES = ("no_figures", "mirror_reference", "mirrored")
MIRROR_SWITCHES = ("mirror_reference", "mirrored")
#: The options that name input files (their contents are part of the job's hash).
FILE_OPTIONS = ("reference_keytimes", "actor", "joint_map")
#: The Dask worker resource a job takes: one job at a time per worker that declares it (the
#: workers of run's own LocalCluster do), its threads all the core's.
RESOURCE = "motionrecon"
INSTALL_HINT = ('motionrecon batch needs Dask: pip install "motionrecon[batch]" (or, in a checkout, '
                "pip install -r requirements-batch.txt)")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")


@dataclass
class Job:
    """One checked row of a manifest. Paths are absolute; ``args`` is the reconstruct command's
    Namespace for it (its --out and --threads are set where it runs)."""

    name: str
    features: str
    keytimes: str | None
    reference: str | None
    library: str | None
    options: dict
    args: argparse.Namespace
    where: str

    def files(self) -> dict[str, str]:
        """Every input file by role (the library's clips aside)."""
        out = {"features": self.features}
        for role in ("keytimes", "reference"):
            if getattr(self, role):
                out[role] = getattr(self, role)
        for role in FILE_OPTIONS:
            value = getattr(self.args, role)
            if value and not (role == "joint_map" and value == "cmu"):
                out[role] = value
        return out

    def library_files(self) -> list[str]:
        """The library's files that reconstruct reads: its clips and their side-cars."""
        if not self.library:
            return []
        folder = Path(self.library)
        return sorted(str(p) for p in folder.iterdir() if p.is_file() and p.name.endswith((".bvh",
                                                                                          ".keytimes.json")))


@dataclass
class JobResult:
    """A job's line of the summary. ``status``: "done" (run now), "skipped" (its folder was
    complete and matched) or "failed" (``error`` says why, in one line). ``means``: Table 2's
    mean e(t) per row (original, timewarped, reconstructed); ``flags``: the physical checks'."""

    name: str
    status: str
    error: str | None = None
    seconds: float = 0.0
    means: dict = field(default_factory=dict)
    flags: list = field(default_factory=list)
    folder: str = ""
    worker: str | None = None
    traceback: str | None = None

    @property
    def ok(self) -> bool:
        return self.status != "failed"


# ---- the manifest ---------------------------------------------------------------------------------


class _Raising(argparse.ArgumentParser):
    def error(self, message):
        raise MotionreconError(message)


def _parser() -> argparse.ArgumentParser:
    from .cli import add_reconstruct_arguments

    p = _Raising(prog="motionrecon reconstruct", add_help=False)
    add_reconstruct_arguments(p)
    return p


def load_manifest(path: str | os.PathLike) -> list[Job]:
    """The jobs of a manifest file (``.json`` or ``.csv``, docs/batch.md), every row checked;
    relative paths are taken from the manifest's folder."""
    path = os.fspath(path)
    suffix = Path(path).suffix.lower()
    if suffix == ".json":
        from ._io import read_json

        data = read_json(path, "batch manifest")
        rows = data.get("jobs") if isinstance(data, dict) else data
        if not isinstance(rows, list):
            raise MotionreconError(f"{path}: a JSON manifest is a list of jobs or {{\"jobs\": [...]}}")
    elif suffix == ".csv":
        try:
            with open(path, encoding="utf-8-sig", newline="") as f:  # (-sig: a spreadsheet's BOM)
                text = f.read()
        except OSError as e:
            raise MotionreconError(f"{path}: cannot read the manifest ({e.strerror})") from None
        except UnicodeDecodeError:
            raise MotionreconError(f"{path}: not UTF-8 text") from None
        reader = csv.DictReader(io.StringIO(text))
        rows = []
        try:
            for r in reader:
                if None in r:
                    raise MotionreconError(f"{path}: line {reader.line_num}: more cells than the header has "
                                           "columns")
                rows.append({k.strip(): v.strip() for k, v in r.items() if v is not None and v.strip()})
        except csv.Error as e:
            raise MotionreconError(f"{path}: line {reader.line_num}: {e}") from None
        rows = [_csv_row(r) for r in rows]
    else:
        raise MotionreconError(f"{path}: a manifest is a .json or a .csv file")
    return make_jobs(rows, base=os.path.dirname(os.path.abspath(path)), where=path)


def _csv_row(cells: dict) -> dict:
    """A CSV row as a JSON one: the columns that are not row fields are options."""
    row = {k: v for k, v in cells.items() if k in ROW_FIELDS and k != "options"}
    options = {k: v for k, v in cells.items() if k not in ROW_FIELDS}
    if "options" in cells:
        options["options"] = cells["options"]  # refused below, naming it
    row["options"] = options
    return row


def make_jobs(rows: Sequence[Mapping], base: str | os.PathLike | None = None, where: str = "jobs",
              out: str | os.PathLike | None = None) -> list[Job]:
    """Check every row (a mapping with the fields of a JSON manifest's job) and make its Job.
    Relative paths are taken from ``base`` (default: the current folder). With ``out`` each
    job's result folder is checked too. Errors name the row and the field."""
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise MotionreconError(f"{where}: the jobs are a list of rows")
    if not rows:
        raise MotionreconError(f"{where}: no jobs")
    base = os.path.abspath(base or os.getcwd())
    parser = _parser()
    jobs, seen = [], {}
    for n, row in enumerate(rows, 1):
        job = _job(row, n, base, where, parser)
        key = job.name.casefold()
        if key in seen:
            raise MotionreconError(f"{job.where}: field name: {job.name!r} is also row {seen[key]}'s; every "
                                   "job needs a result folder of its own")
        seen[key] = n
        if out is not None:
            from .outputs import check_output_dir

            try:
                check_output_dir(Path(out) / job.name, _own())
            except MotionreconError as e:
                raise MotionreconError(f"{job.where}: field name: {e}") from None
        jobs.append(job)
    return jobs


def _own() -> tuple[str, ...]:
    from .outputs import OUTPUT_FILES

    return OUTPUT_FILES + (MARK_FILE,)


def _text(value, field_name: str, where: str) -> str | None:
    if value is None or value == "":
        return None
    if not isinstance(value, str):
        raise MotionreconError(f"{where}: field {field_name}: expected a path (a string), not {value!r}")
    return value


def _path(value: str | None, base: str) -> str | None:
    return None if value is None else os.path.abspath(os.path.join(base, os.path.expanduser(value)))


def _job(row, n: int, base: str, where: str, parser: argparse.ArgumentParser) -> Job:
    at = f"{where}: row {n}"
    if not isinstance(row, Mapping):
        raise MotionreconError(f"{at}: a job is an object with the fields {', '.join(ROW_FIELDS)}")
    name = row.get("name")
    if isinstance(name, str) and _NAME.match(name):
        at += f" ({name})"
    unknown = [k for k in row if k not in ROW_FIELDS]
    if unknown:
        raise MotionreconError(f"{at}: field {unknown[0]}: not a field of a job (fields: "
                               f"{', '.join(ROW_FIELDS)}; reconstruct's options go in options)")
    if not isinstance(name, str) or not name:
        raise MotionreconError(f"{at}: field name: missing; every job needs the name of its result folder")
    if not _NAME.match(name) or name in SUMMARY_FILES:
        raise MotionreconError(f"{at}: field name: {name!r} is not a folder name of letters, digits, '.', "
                               "'_' and '-' (1-128, starting with a letter or a digit)")
    features = _path(_text(row.get("features"), "features", at), base)
    if features is None:
        raise MotionreconError(f"{at}: field features: missing; give the video's features file")
    keytimes = _text(row.get("keytimes"), "keytimes", at)
    keytimes = None if keytimes is None or keytimes.lower() == "none" else _path(keytimes, base)
    reference = _path(_text(row.get("reference"), "reference", at), base)
    library = _path(_text(row.get("library"), "library", at), base)
    options = row.get("options") or {}
    if not isinstance(options, Mapping):
        raise MotionreconError(f"{at}: field options: expected an object of reconstruct options, e.g. "
                               '{"knot_spacing": 4}')
    argv = ["--features", features, "--out", "-"]
    for flag, value in (("--keytimes", keytimes), ("--reference", reference), ("--library", library)):
        if value is not None:
            argv += [flag, value]
    given = {}
    for key, value in options.items():
        dest = str(key).replace("-", "_")
        what = f"{at}: field {key}"
        if dest not in JOB_OPTIONS:
            extra = (" (the batch's --threads-per-worker sets it)" if dest == "threads" else
                     " (a row field)" if dest in ROW_FIELDS else "")
            raise MotionreconError(f"{what}: not an option a job can set{extra}; options: "
                                   f"{', '.join(JOB_OPTIONS)}")
        if value is None or value == "":
            continue
        flag = "--" + dest.replace("_", "-")
        if dest in SWITCHES:
            on = _boolean(value)
            if on is None:
                raise MotionreconError(f"{what}: expected true or false, not {value!r}")
            if on:
                argv.append(flag)
            given[dest] = on
            continue
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise MotionreconError(f"{what}: expected a number or a string, not {value!r}")
        if dest in FILE_OPTIONS and not (dest == "joint_map" and value == "cmu"):
            value = _path(_text(value, key, at), base)
        try:
            parser.parse_args(["--features", features, "--out", "-", f"{flag}={value}"])
        except MotionreconError as e:
            raise MotionreconError(f"{what}: {str(e).replace(f'argument {flag}: ', '')}") from None
        argv.append(f"{flag}={value}")
        given[dest] = value
    try:
        args = parser.parse_args(argv)
    except MotionreconError as e:
        raise MotionreconError(f"{at}: {e}") from None
    job = Job(name, features, keytimes, reference, library, given, args, at)
    _check(job)
    return job


def _boolean(value) -> bool | None:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("true", "yes", "1", "false", "no", "0"):
        return value.lower() in ("true", "yes", "1")
    return None


def _check(job: Job) -> None:
    """What a row's job can be checked for without reading its files: the CLI's own checks of
    the sources and the options, and that every named file is there."""
    from . import cli

    at = job.where
    try:
        cli.check_sources(job.reference, job.keytimes, job.args)
    except MotionreconError as e:
        raise MotionreconError(f"{at}: fields reference/library/keytimes: {e}") from None
    try:
        cli._options(argparse.Namespace(**{**vars(job.args), "actor": None}))
        if job.args.reference_range:
            cli._parse_range(job.args.reference_range)
    except MotionreconError as e:
        raise MotionreconError(f"{at}: options: {e}") from None
    if job.reference and not os.path.isfile(job.reference):
        raise MotionreconError(f"{at}: field reference: {job.reference}: no such file")
    if job.reference and not job.args.reference_keytimes:
        side_car = str(Path(job.reference).with_suffix(".keytimes.json"))
        if not os.path.isfile(side_car):
            raise MotionreconError(f"{at}: field reference_keytimes: the reference has no keytime side-car "
                                   f"{side_car}; give reference_keytimes")
        job.args.reference_keytimes = side_car  # named, so that it is hashed and shipped as the others
    for role, path in job.files().items():
        if not os.path.isfile(path):
            raise MotionreconError(f"{at}: field {role}: {path}: no such file")
    if job.library:
        if not os.path.isdir(job.library):
            raise MotionreconError(f"{at}: field library: {job.library}: not a folder")
        if not any(p.endswith(".bvh") for p in job.library_files()):
            raise MotionreconError(f"{at}: field library: {job.library}: no .bvh files")


# ---- hashes and finished folders ------------------------------------------------------------------


def _file_hash(path: str, cache: dict) -> str:
    st = os.stat(path)
    key = (path, st.st_size, st.st_mtime_ns)
    if key not in cache:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        cache[key] = h.hexdigest()
    return cache[key]


def job_hash(job: Job, cache: dict | None = None) -> str:
    """sha256 of the job's input files' contents, its options (with their defaults) and the
    package's version: the same for a job whose result would be the same."""
    from . import __version__

    cache = {} if cache is None else cache
    record = {
        "motionrecon": __version__,
        "files": {role: _file_hash(p, cache) for role, p in job.files().items()},
        "library": {os.path.basename(p): _file_hash(p, cache) for p in job.library_files()},
        "options": {k: getattr(job.args, k) for k in JOB_OPTIONS
                    if k not in FILE_OPTIONS and (k not in MIRROR_SWITCHES or getattr(job.args, k))},
        "joint_map": job.args.joint_map == "cmu",
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def _expected(job: Job) -> tuple[str, ...]:
    from .outputs import FIGURE_FILES, OUTPUT_FILES

    return tuple(n for n in OUTPUT_FILES if not (job.args.no_figures and n in FIGURE_FILES)) + (MARK_FILE,)


def finished(job: Job, folder: str | os.PathLike, digest: str) -> bool:
    """True when ``folder`` holds the whole result of this job (its mark's hash is ``digest``)."""
    folder = Path(folder)
    try:
        mark = json.loads((folder / MARK_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (isinstance(mark, dict) and mark.get("hash") == digest
            and all((folder / n).is_file() for n in _expected(job)))


def _mark(job: Job, digest: str) -> str:
    from . import __version__

    return json.dumps({"name": job.name, "hash": digest, "motionrecon": __version__, "inputs": job.files(),
                       "library": job.library, "options": job.options}, indent=1) + "\n"


def _from_report(folder: Path) -> tuple[dict, list]:
    """Table 2's means and the physical checks' flags of a finished folder's report.json."""
    try:
        report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
        means = {r["row"]: r["mean"] for r in report.get("table2", [])}
        return means, list((report.get("physics") or {}).get("flags", []))
    except (OSError, ValueError, KeyError, TypeError):
        return {}, []


# ---- a job, on a worker ---------------------------------------------------------------------------


def _run_job(spec: dict, payload: dict | None = None) -> dict:
    """Run one job where the worker is (a Dask task, or in this process): everything it raises
    becomes a failed record, so that only a lost worker reaches Dask's retries. ``payload``:
    the input files' bytes (--ship-inputs), role -> (file name, bytes); the library's under
    "library" as a list of (file name, bytes); the result's files then come back as bytes."""
    import shutil
    import socket
    import tempfile
    import traceback

    from . import cli

    t0 = time.perf_counter()
    args = copy.copy(spec["args"])
    args.threads = spec["threads"]
    args.quiet = True
    paths = {"features": spec["features"], "keytimes": spec["keytimes"], "reference": spec["reference"]}
    out, shown, tmp = spec["out"], {}, None
    record = {"name": spec["name"], "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        if payload is not None:
            tmp = tempfile.mkdtemp(prefix="motionrecon-batch-")
            for role, value in payload.items():
                folder = os.path.join(tmp, role)
                os.mkdir(folder)
                if role == "library":
                    for fname, data in value:
                        Path(folder, fname).write_bytes(data)
                    shown[folder] = spec["library"]
                    args.library = folder
                    continue
                fname, data = value
                local = os.path.join(folder, fname)
                Path(local).write_bytes(data)
                original = spec["files"][role]
                shown[local] = original
                if role in paths:
                    paths[role] = local
                else:
                    setattr(args, role, local)
            out = os.path.join(tmp, "out", spec["name"])
        result, _, _ = cli.reconstruct_folder(paths["reference"], paths["features"], paths["keytimes"], out,
                                              args, extra={MARK_FILE: spec["mark"]}, shown=shown or None)
        record.update(status="done", means={r["row"]: r["mean"] for r in result.table()},
                      flags=list(result.physics.flags) if result.physics is not None else [])
        if payload is not None:
            record["files"] = {e.name: Path(e.path).read_bytes() for e in os.scandir(out) if e.is_file()}
    except (MotionreconError, OSError) as e:
        record.update(status="failed", error=cli._one_line(e))
    except MemoryError:
        record.update(status="failed", error="out of memory; give a shorter clip or video (start/end)")
    except Exception as e:  # a bug of ours: the job fails with it, the others go on
        record.update(status="failed", error=f"internal error ({type(e).__name__}: {cli._one_line(e)})",
                      traceback=traceback.format_exc())
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    for key in ("error", "traceback"):  # the files as the manifest names them, not the copies here
        for real, show in shown.items():
            if record.get(key):
                record[key] = record[key].replace(real, show)
    record["seconds"] = time.perf_counter() - t0
    return record


def _store(folder: Path, files: dict) -> None:
    """A shipped result's files switched in as ``folder``, whole (as write_outputs does)."""
    from ._swap import result_folder
    from .outputs import DERIVED_FILES

    with result_folder(folder, _own(), DERIVED_FILES) as t:
        for name, data in files.items():
            (t / name).write_bytes(data)


# ---- the batch ------------------------------------------------------------------------------------


class _Progress:
    """Done / failed / running, the rate and the time left on stderr: one line redrawn on a
    terminal, a line per finished job otherwise; silent when ``quiet``."""

    def __init__(self, total: int, skipped: int, slots: int, quiet: bool) -> None:
        self.total, self.skipped, self.slots, self.quiet = total, skipped, slots, quiet
        self.done = self.failed = 0
        self.tty = sys.stderr.isatty()
        self.start = time.perf_counter()

    def line(self) -> str:
        finished = self.done + self.failed
        left = self.total - finished
        elapsed = time.perf_counter() - self.start
        rate = finished / elapsed if elapsed > 0 else 0.0
        eta = f"about {left / rate:.0f} s left" if rate > 0 and left else ("" if not left else "time left: ?")
        bar = "#" * (20 * finished // max(self.total, 1))
        return (f"[{bar:<20}] {finished}/{self.total}: {self.done} done, {self.failed} failed, "
                f"{min(left, self.slots)} running" + (f", {self.skipped} skipped" if self.skipped else "")
                + f"; {rate:.2f} jobs/s" + (f", {eta}" if eta else ""))

    def show(self, event: str | None = None) -> None:
        if self.quiet:
            return
        if self.tty:
            if event:
                sys.stderr.write("\r" + event.ljust(100) + "\n")
            end = "\n" if self.done + self.failed == self.total else ""
            sys.stderr.write("\r" + self.line().ljust(100) + end)
        else:
            sys.stderr.write((f"{event} | " if event else "") + self.line() + "\n")
        sys.stderr.flush()

    def note(self, text: str) -> None:
        if not self.quiet:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()


def _dask():
    try:
        import distributed
    except ImportError:
        raise MotionreconError(INSTALL_HINT) from None
    return distributed


def run(jobs, out: str | os.PathLike, client=None, *, scheduler: str | None = None,
        workers: int | None = None, threads_per_worker: int = 1, force: bool = False,
        ship_inputs: bool = False, retries: int = 2, quiet: bool = True,
        cluster_options: Mapping | None = None) -> list[JobResult]:
    """Run a batch: ``jobs`` is a manifest file, a list of rows (mappings as a JSON manifest's,
    relative paths from the current folder) or of :class:`Job`. Every job writes ``out/<name>/``
    as ``motionrecon reconstruct`` does; ``out/batch_summary.{csv,json,md}`` list them.

    ``client``: a ``distributed.Client`` to use (left open); else one to ``scheduler`` (an
    address), else a ``distributed.LocalCluster`` of ``workers`` processes (default: the cores)
    with ``threads_per_worker`` threads, closed at the end (``cluster_options``: more of its
    arguments). Each job's solver uses ``threads_per_worker`` threads. ``force``: rerun the jobs
    whose folder is already complete. ``ship_inputs``: send the input files' bytes to the
    workers and their results back (workers without the client's filesystem). ``retries``: how
    often a job whose worker was lost runs again, on the batch's own LocalCluster (an existing
    cluster keeps its scheduler's ``distributed.scheduler.allowed-failures``). Returns a
    JobResult per job, in order."""
    t0 = time.perf_counter()
    distributed = _dask()
    if threads_per_worker < 1:
        raise MotionreconError(f"--threads-per-worker {threads_per_worker}: give 1 or more")
    if workers is not None and workers < 1:
        raise MotionreconError(f"--workers {workers}: give 1 or more")
    if retries < 0:
        raise MotionreconError(f"--retries {retries}: give 0 or more")
    if workers is not None and (client is not None or scheduler):
        raise MotionreconError("--workers: an existing cluster has its own workers; leave it out with "
                               "--scheduler")
    # Absolute: the workers resolve the result folders, and their working folder is not ours.
    out = Path(os.path.abspath(out))
    if out.exists() and not out.is_dir():
        raise MotionreconError(f"--out {out}: exists and is not a folder; give a folder (it is created if "
                               "needed)")
    if isinstance(jobs, (str, os.PathLike)):
        jobs = load_manifest(jobs)
    elif all(isinstance(j, Job) for j in jobs) and jobs:
        jobs = list(jobs)
    else:
        jobs = make_jobs(jobs)
    from .outputs import check_output_dir

    for job in jobs:
        try:
            check_output_dir(out / job.name, _own())
        except MotionreconError as e:
            raise MotionreconError(f"{job.where}: field name: {e}") from None
    cache: dict = {}
    digests = [job_hash(j, cache) for j in jobs]
    results: list[JobResult | None] = [None] * len(jobs)
    todo = []
    for i, (job, digest) in enumerate(zip(jobs, digests)):
        folder = out / job.name
        if not force and finished(job, folder, digest):
            means, flags = _from_report(folder)
            results[i] = JobResult(job.name, "skipped", means=means, flags=flags, folder=str(folder))
        else:
            todo.append(i)
    if todo:
        _submit_all(distributed, jobs, digests, todo, results, out, client, scheduler, workers,
                    threads_per_worker, ship_inputs, retries, quiet, cluster_options)
    write_summary(out, results, time.perf_counter() - t0)
    return results


def _submit_all(distributed, jobs, digests, todo, results, out, client, scheduler, workers, threads, ship,
                retries, quiet, cluster_options) -> None:
    import dask

    with contextlib.ExitStack() as stack:
        own = client is None
        if own and scheduler:
            try:
                client = stack.enter_context(distributed.Client(scheduler, timeout="20s"))
            except (OSError, ValueError) as e:
                raise MotionreconError(f"--scheduler {scheduler}: cannot connect ({e})") from None
        elif own:
            from ._swap import clean_stale

            # After the cluster is closed (last): what workers killed mid-job left in OUT goes.
            stack.callback(clean_stale, out)
            n = workers or os.cpu_count() or 1
            # silence_logs: the workers' notes of jobs cancelled when a batch is interrupted.
            options = {"n_workers": n, "threads_per_worker": threads, "processes": True,
                       "resources": {RESOURCE: 1}, "silence_logs": logging.ERROR, **(cluster_options or {})}
            from ._swap import _held

            # The command line's SIGINT / SIGTERM wait (_held) until the cluster is in the
            # ExitStack, which closes it: a signal that other threads catch while it starts
            # would otherwise interrupt its construction and leave its workers running.
            with dask.config.set({"distributed.scheduler.allowed-failures": retries}), _sigint_blocked(), \
                    _held():
                cluster = stack.enter_context(distributed.LocalCluster(**options))
            client = stack.enter_context(distributed.Client(cluster))
        out.mkdir(parents=True, exist_ok=True)  # (not before the cluster is there)
        info = client.scheduler_info()
        members = info.get("workers", {}).values()
        slots = sum(w.get("nthreads", 1) for w in members) or 1
        per_job = {}
        if members and all(RESOURCE in (w.get("resources") or {}) for w in members):
            per_job = {"resources": {RESOURCE: 1}}
            slots = len(members)
        progress = _Progress(len(todo), len(jobs) - len(todo), slots, quiet)
        if "dashboard" in (info.get("services") or {}):
            import importlib.util

            plain = own and not scheduler and importlib.util.find_spec("bokeh") is None
            progress.note(f"dashboard: {client.dashboard_link}"
                          + (" (its pages need bokeh: pip install bokeh)" if plain else ""))
        skipped = len(jobs) - len(todo)
        progress.note(f"batch: {len(todo)} jobs on {len(members)} workers"
                      + (f" ({skipped} finished before, skipped)" if skipped else ""))
        shipped: dict[str, object] = {}
        futures = {}
        try:
            for i in todo:
                job = jobs[i]
                spec = {"name": job.name, "features": job.features, "keytimes": job.keytimes,
                        "reference": job.reference, "library": job.library, "args": job.args,
                        "threads": threads, "files": job.files(), "mark": _mark(job, digests[i]),
                        "out": None if ship else str(out / job.name)}
                payload = _payload(client, job, shipped) if ship else None
                f = client.submit(_run_job, spec, payload, key=f"motionrecon-{job.name}-{uuid.uuid4().hex}",
                                  pure=False, retries=retries, priority=len(jobs) - i, **per_job)
                futures[f] = i
            progress.show()
            for f in distributed.as_completed(list(futures)):
                i = futures[f]
                job = jobs[i]
                try:
                    record = f.result()
                except Exception as e:  # the task itself failed: a lost worker, beyond its retries
                    from .cli import _one_line

                    lost = type(e).__name__ == "KilledWorker"
                    record = {"status": "failed",
                              "error": ("worker lost: " if lost else f"{type(e).__name__}: ") + _one_line(e)}
                files = record.pop("files", None)
                if files is not None:
                    try:
                        _store(out / job.name, files)
                    except (MotionreconError, OSError) as e:
                        from .cli import _one_line

                        record.update(status="failed", error=f"--out {out / job.name}: could not write the "
                                                             f"result ({_one_line(e)})")
                results[i] = JobResult(job.name, record["status"], record.get("error"),
                                       record.get("seconds", 0.0), record.get("means", {}),
                                       record.get("flags", []), str(out / job.name), record.get("worker"),
                                       record.get("traceback"))
                if record["status"] == "failed":
                    progress.failed += 1
                    progress.show(f"failed: {job.name}: {record['error']}")
                else:
                    progress.done += 1
                    progress.show(f"done: {job.name} ({record.get('seconds', 0.0):.2f} s)"
                                  if not progress.tty else None)
        except BaseException:
            # Interrupted: our own cluster closes with every job on it (what its workers were
            # writing is removed after it); on an existing cluster the queued jobs are cancelled
            # and the running ones finish on their own.
            if not own or scheduler:
                with contextlib.suppress(Exception):
                    client.cancel(list(futures))
            raise


@contextlib.contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread while the local cluster starts: the threads it starts and the
    worker processes they start inherit the mask, so that a Ctrl-C on the terminal (sent to the
    whole process group) reaches this process alone, which closes the cluster; here the signal
    waits until the block ends."""
    import signal
    from multiprocessing import resource_tracker

    try:
        # multiprocessing's resource tracker, when it starts, unblocks SIGINT in the thread that
        # started it: started first, it leaves the block alone.
        resource_tracker.ensure_running()
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    except (AttributeError, OSError, ValueError):  # no POSIX signal masks here
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _payload(client, job: Job, shipped: dict) -> dict:
    """The job's input files as Dask data (each distinct file sent once, by its hash)."""
    cache: dict = {}

    def scatter(key: str, data):
        if key not in shipped:
            shipped[key] = client.scatter([data], hash=False)[0]
        return shipped[key]

    payload = {}
    for role, path in job.files().items():
        digest = _file_hash(path, cache)
        payload[role] = (os.path.basename(path), scatter(digest, Path(path).read_bytes()))
    if job.library:
        files = job.library_files()
        key = "library:" + ",".join(_file_hash(p, cache) for p in files)
        payload["library"] = scatter(key, [(os.path.basename(p), Path(p).read_bytes()) for p in files])
    return payload


# ---- the summary ----------------------------------------------------------------------------------

_ROWS = ("original", "timewarped", "reconstructed")


def _csv_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def write_summary(out: str | os.PathLike, results: Sequence[JobResult], seconds: float) -> dict[str, Path]:
    """OUT/batch_summary.csv, .json and .md: per job its status, error, time, Table 2's means and
    the physical checks' flags (each file replaced atomically)."""
    from ._io import atomic_write_text

    out = Path(out)
    counts = {s: sum(r.status == s for r in results) for s in ("done", "skipped", "failed")}
    rows = []
    for r in results:
        rows.append({"name": r.name, "status": r.status, "error": r.error or "", "seconds": r.seconds,
                     **{f"mean_{k}": r.means.get(k) for k in _ROWS}, "flags": "; ".join(r.flags),
                     "folder": r.folder, "worker": r.worker or ""})
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: _csv_value(v) for k, v in row.items()})
    paths = {name: out / name for name in SUMMARY_FILES}
    atomic_write_text(str(paths["batch_summary.csv"]), buf.getvalue())
    data = {"jobs": len(results), **counts, "seconds": seconds, "ok": counts["failed"] == 0,
            "results": [asdict(r) for r in results]}
    atomic_write_text(str(paths["batch_summary.json"]), json.dumps(data, indent=1) + "\n")

    def mean(v):
        return "" if v is None else f"{v:.3g}"

    lines = ["# Batch summary", "",
             f"{len(results)} jobs: {counts['done']} done, {counts['skipped']} skipped (finished before), "
             f"{counts['failed']} failed; {seconds:.1f} s.", "",
             "Means of e(t) (eq. 13, Table 2's rows); flags: what the physical checks found implausible.", "",
             "| job | status | time (s) | original | timewarped | reconstructed | flags / error |",
             "|---|---|---:|---:|---:|---:|---|"]
    for r in results:
        note = r.error if r.status == "failed" else "; ".join(r.flags) or "-"
        note = note.replace("|", "\\|")
        lines.append(f"| {r.name} | {r.status} | {r.seconds:.2f} | {mean(r.means.get('original'))} | "
                     f"{mean(r.means.get('timewarped'))} | {mean(r.means.get('reconstructed'))} | {note} |")
    atomic_write_text(str(paths["batch_summary.md"]), "\n".join(lines) + "\n")
    return paths
