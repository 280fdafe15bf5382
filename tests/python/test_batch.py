"""motionrecon batch: a manifest of jobs on a Dask LocalCluster of two worker processes.

The jobs are synthetic videos of CMU 10_02's kick (1.2 s, 30 Hz, each its own camera, noise and
reconstruct options) reconstructed with CMU 10_01's kick; one job's features file is broken. The
good jobs' results must be the bytes a one-off `motionrecon reconstruct` writes, the bad one is
reported, a rerun skips everything, and a batch killed half-way resumes with the rest only.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")  # the batch extra (requirements-batch.txt)

import psutil  # noqa: E402  (a dependency of distributed)

import motionrecon as mr  # noqa: E402
from conftest import MOCAP  # noqa: E402
from motionrecon import batch  # noqa: E402
from motionrecon.cli import main  # noqa: E402
from motionrecon.errors import MotionreconError  # noqa: E402

REFERENCE = MOCAP / "cmu_10_01_soccer_kick.bvh"
CLI = str(Path(sys.executable).with_name("motionrecon"))
#: Per good job: the video (azimuth, seed) and the reconstruct options, all different.
GOOD = [
    ("side", 60.0, 1, {}),
    ("front", 20.0, 2, {"no_figures": True}),
    ("smooth", 90.0, 3, {"knot_spacing": 4, "no_figures": True}),
    ("weak", 45.0, 4, {"focal": "inf", "no_figures": True}),
    ("cm", 120.0, 5, {"bvh_unit": "cm", "loss": "huber", "no_figures": True}),
    ("rate", 75.0, 6, {"output_fps": 60, "no_figures": True}),
]


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> Path:
    """features_<name>.json and keytimes.json of each good job, and a broken features file."""
    from motionrecon.features import TrackingCamera, save_features, synthesize_features

    folder = tmp_path_factory.mktemp("batch_inputs")
    actor = mr.load_bvh(MOCAP / "cmu_10_02_soccer_kick.bvh")
    for name, azimuth, seed, _ in GOOD:
        video = synthesize_features(actor, TrackingCamera(azimuth=azimuth), fps=30.0, noise_px=2.0,
                                    occlusion=0.1, seed=seed, start=2.25, end=3.45)
        save_features(video, folder / f"features_{name}.json")
    keys = mr.load_keytimes(MOCAP / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    mr.save_keytimes(keys, folder / "keytimes.json")
    (folder / "features_broken.json").write_text('{"fps": 30, "image_size": [1920, 1080], "joints": '
                                                 '["Hips"], "frames": [[[1, 2]]]}')
    return folder


def _rows(videos: Path, extra: int = 0) -> list[dict]:
    """The manifest's rows (relative paths, from the manifest's folder): the good jobs, the bad
    one, and ``extra`` more copies of the good ones under other names."""
    rows = [{"name": name, "features": f"features_{name}.json", "keytimes": "keytimes.json",
             "reference": str(REFERENCE), "options": {"reference_range": "4.2:5.7", **options}}
            for name, _, _, options in GOOD]
    rows.insert(3, {"name": "broken", "features": "features_broken.json", "keytimes": "keytimes.json",
                    "reference": str(REFERENCE), "options": {"reference_range": "4.2:5.7"}})
    for k in range(extra):
        name, _, _, options = GOOD[k % len(GOOD)]
        rows.append({**rows[0], "name": f"copy{k:02d}", "features": f"features_{name}.json",
                     "options": {"reference_range": "4.2:5.7", **options}})
    return rows


def _manifest(videos: Path, name: str = "jobs.json", extra: int = 0) -> Path:
    path = videos / name
    path.write_text(json.dumps({"jobs": _rows(videos, extra)}, indent=1))
    return path


def _alive(p: psutil.Process) -> bool:
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _live_children() -> list[psutil.Process]:
    """This process's live descendants, but multiprocessing's resource tracker (started with the
    first worker process, it lives as long as this process)."""
    out = []
    for p in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            if _alive(p) and "resource_tracker" not in " ".join(p.cmdline()):
                out.append(p)
    return out


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of 2 worker processes, one thread each, as the batch's own; closed after
    the module, and its processes gone."""
    before = {p.pid for p in _live_children()}
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       resources={batch.RESOURCE: 1}, dashboard_address=":0")
    c = distributed.Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and {p.pid for p in _live_children()} - before:
            time.sleep(0.1)
        assert not {p.pid for p in _live_children()} - before, "the cluster left processes behind"


def _one_off(videos: Path, name: str, options: dict, out: Path) -> None:
    args = ["reconstruct", "--reference", str(REFERENCE), "--features", str(videos / f"features_{name}.json"),
            "--keytimes", str(videos / "keytimes.json"), "--out", str(out), "--quiet"]
    for key, value in {"reference_range": "4.2:5.7", **options}.items():
        flag = "--" + key.replace("_", "-")
        args += [flag] if value is True else [f"{flag}={value}"]
    assert main(args) == 0


def _report(path: Path) -> dict:
    """report.json without what depends on the run's time and threads."""
    r = json.loads(path.read_text())
    r.pop("timings_s")
    r["solver"] = re.sub(r"; [0-9.]+ ms on \d+ threads?", "", r["solver"])
    return r


def _inode(folder: Path) -> int:
    return (folder / "motion.bvh").stat().st_ino


def test_batch_equals_one_off_runs_reports_the_bad_job_and_skips_on_a_rerun(videos, client, tmp_path,
                                                                               capfd):
    manifest = _manifest(videos)
    out = tmp_path / "out"
    results = batch.run(manifest, out, client=client, quiet=False)
    assert [r.name for r in results] == [r["name"] for r in _rows(videos)]
    status = {r.name: r for r in results}
    bad = status.pop("broken")
    assert bad.status == "failed" and "features_broken.json" in bad.error and "frames" in bad.error
    assert "\n" not in bad.error
    assert not (out / "broken").exists()
    assert all(r.status == "done" for r in status.values()), [(r.name, r.error) for r in status.values()]
    err = capfd.readouterr().err
    assert "failed: broken:" in err and "7/7: 6 done, 1 failed" in err
    for name, _, _, options in GOOD:
        one = tmp_path / "one" / name
        _one_off(videos, name, options, one)
        got = out / name
        for f in ("motion.bvh", "cameras.json"):
            assert (got / f).read_bytes() == (one / f).read_bytes(), (name, f)
        assert _report(got / "report.json") == _report(one / "report.json"), name
        expected = sorted(p.name for p in one.iterdir()) + [batch.MARK_FILE]
        assert sorted(p.name for p in got.iterdir()) == sorted(expected)
        assert status[name].means["reconstructed"] == pytest.approx(
            next(r["mean"] for r in json.loads((one / "report.json").read_text())["table2"]
                 if r["row"] == "reconstructed"))
    # The summary: one line per job, in the manifest's order.
    with open(out / "batch_summary.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["name"] for r in table] == [r.name for r in results]
    assert {r["status"] for r in table if r["name"] != "broken"} == {"done"}
    assert table[3]["status"] == "failed" and table[3]["error"] == bad.error
    assert all(float(r["mean_reconstructed"]) < float(r["mean_original"])
               for r in table if r["name"] != "broken")
    summary = json.loads((out / "batch_summary.json").read_text())
    assert summary["ok"] is False and (summary["done"], summary["failed"]) == (6, 1)
    assert "| broken | failed |" in (out / "batch_summary.md").read_text()

    # A rerun skips every finished job (their folders untouched) and tries the bad one again.
    inodes = {name: _inode(out / name) for name in status}
    again = batch.run(manifest, out, client=client)
    assert {r.name: r.status for r in again} == {**dict.fromkeys(status, "skipped"), "broken": "failed"}
    assert {name: _inode(out / name) for name in status} == inodes
    assert next(r for r in again if r.name == "side").means == status["side"].means  # from its report

    # A changed option is a new job; force=True redoes all of them. (Rows given to run() take
    # relative paths from the current folder: these are absolute.)
    rows = _rows(videos)
    rows[0]["options"]["knot_spacing"] = 2
    moved = [{**r, "features": str(videos / r["features"]), "keytimes": str(videos / r["keytimes"])}
             for r in rows if r["name"] != "broken"]
    third = batch.run(moved, out, client=client)
    assert {r.name: r.status for r in third} == {"side": "done",
                                                 **{n: "skipped" for n in status if n != "side"}}
    forced = batch.run(moved, out, client=client, force=True)
    assert all(r.status == "done" for r in forced)
    assert all(_inode(out / n) != inodes[n] for n in status if n != "side")

    # A plain reconstruct into a batch's folder makes it that run's result: the batch's mark
    # goes with the old result, and the next batch redoes the job instead of skipping it.
    _one_off(videos, "front", {"no_figures": True, "knot_spacing": 3}, out / "front")
    assert not (out / "front" / batch.MARK_FILE).exists()
    fourth = batch.run(moved, out, client=client)
    assert {r.name: r.status for r in fourth} == {"front": "done",
                                                  **{n: "skipped" for n in status if n != "front"}}


def test_shipped_inputs_give_the_same_result_and_report_the_real_paths(videos, client, tmp_path):
    rows = [r for r in _rows(videos) if r["name"] in ("side", "broken", "weak")]
    library = tmp_path / "library"
    library.mkdir()
    for f in ("cmu_10_01_soccer_kick.bvh", "cmu_10_01_soccer_kick.keytimes.json", "cmu_10_04_walk.bvh",
              "cmu_10_04_walk.keytimes.json"):
        (library / f).write_bytes((MOCAP / f).read_bytes())
    rows.append({"name": "chosen", "features": "features_front.json", "library": str(library),
                 "options": {"no_figures": True}})
    path = videos / "shipped.json"
    path.write_text(json.dumps(rows))
    by_path = batch.run(path, tmp_path / "by_path", client=client)
    shipped = batch.run(path, tmp_path / "shipped", client=client, ship_inputs=True)
    assert [r.status for r in by_path] == [r.status for r in shipped] == ["done", "failed", "done", "done"]
    assert shipped[1].error == by_path[1].error  # naming the manifest's file, not the worker's copy
    for r in rows:
        if r["name"] == "broken":
            continue
        a, b = tmp_path / "by_path" / r["name"], tmp_path / "shipped" / r["name"]
        assert (a / "motion.bvh").read_bytes() == (b / "motion.bvh").read_bytes()
        assert (a / "cameras.json").read_bytes() == (b / "cameras.json").read_bytes()
        assert _report(a / "report.json") == _report(b / "report.json")  # the paths are the real ones
    choice = json.loads((tmp_path / "shipped" / "chosen" / "report.json").read_text())["inputs"]
    assert choice["reference_choice"]["file"] == str(library / "cmu_10_01_soccer_kick.bvh")
    assert choice["features"] == str(videos / "features_front.json")
    again = batch.run(path, tmp_path / "shipped", client=client, ship_inputs=True)
    assert [r.status for r in again] == ["skipped", "failed", "skipped", "skipped"]


def test_a_killed_batch_resumes_with_the_rest(videos, client, tmp_path):
    """`motionrecon batch` (its own LocalCluster of 2 workers) sent SIGTERM once the first
    result is in: exit 143, no process left, and the rerun does only the jobs not finished."""
    manifest = _manifest(videos, "many.json", extra=14)  # 21 jobs
    out = tmp_path / "out"
    before = {p.pid for p in _live_children()}
    proc = subprocess.Popen([CLI, "batch", str(manifest), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob(f"*/{batch.MARK_FILE}")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.02)
        family = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, stderr
    assert stderr.strip().splitlines()[-1] == "motionrecon: terminated; nothing half-written was left"
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in family):
        time.sleep(0.1)
    assert family and not [p.pid for p in family if _alive(p)]
    assert {p.pid for p in _live_children()} <= before
    jobs = batch.load_manifest(manifest)
    complete = {j.name for j in jobs if batch.finished(j, out / j.name, batch.job_hash(j))}
    assert 0 < len(complete) < len(jobs) - 1, complete  # killed half-way
    assert not [p.name for p in out.iterdir() if p.name.startswith(".motionrecon-")]  # nothing half-written

    resumed = batch.run(manifest, out, client=client)
    assert {r.name for r in resumed if r.status == "skipped"} == complete
    assert {r.name for r in resumed if r.status == "done"} == {j.name for j in jobs} - complete - {"broken"}
    assert all(batch.finished(j, out / j.name, batch.job_hash(j)) for j in jobs if j.name != "broken")
    assert not [p.name for p in out.iterdir() if p.name.startswith(".motionrecon-")]


def _error(rows, tmp_path, **kw) -> str:
    with pytest.raises(MotionreconError) as e:
        batch.make_jobs(rows, base=kw.pop("base", tmp_path), where="jobs.json", **kw)
    return str(e.value)


def test_manifest_errors_name_the_row_and_the_field(videos, tmp_path):
    good = {"name": "a", "features": str(videos / "features_side.json"),
            "keytimes": str(videos / "keytimes.json"), "reference": str(REFERENCE),
            "options": {"reference_range": "4.2:5.7"}}
    batch.make_jobs([good])
    cases = [
        ({**good, "name": ""}, "row 2: field name: missing"),
        ({**good, "name": "../x"}, "row 2: field name: '../x' is not a folder name"),
        ({**good, "name": "a"}, "row 2 (a): field name: 'a' is also row 1's"),
        ({**good, "name": "b", "features": None}, "row 2 (b): field features: missing"),
        ({**good, "name": "b", "features": "nowhere.json"}, "row 2 (b): field features: "),
        ({**good, "name": "b", "colour": 3}, "row 2 (b): field colour: not a field of a job"),
        ({**good, "name": "b", "options": {"knot_spacing": "x"}},
         "row 2 (b): field knot_spacing: invalid float value: 'x'"),
        ({**good, "name": "b", "options": {"loss": "l1"}}, "row 2 (b): field loss: invalid choice: 'l1'"),
        ({**good, "name": "b", "options": {"threads": 4}},
         "row 2 (b): field threads: not an option a job can set"),
        ({**good, "name": "b", "options": {"focal": "-2"}}, "row 2 (b): options: --focal '-2': must be > 0"),
        ({**good, "name": "b", "options": {"no_figures": "maybe"}},
         "row 2 (b): field no_figures: expected true"),
        ({**good, "name": "b", "library": str(MOCAP)}, "row 2 (b): fields reference/library/keytimes: give"),
        ({**good, "name": "b", "reference": str(videos / "keytimes.json")},
         "row 2 (b): field reference_keytimes: the reference has no keytime side-car"),
        ({**good, "name": "b", "reference": str(tmp_path / "nothere.bvh")},
         f"row 2 (b): field reference: {tmp_path / 'nothere.bvh'}: no such file"),
        ({**good, "name": "b", "options": {"actor": "actor.bvh"}}, "row 2 (b): field actor: "),
    ]
    for row, message in cases:
        text = _error([good, row], tmp_path)
        assert text.startswith("jobs.json: ") and message in text, (message, text)
    assert "no jobs" in _error([], tmp_path)
    # A result folder that cannot be switched in is refused up front too.
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a").write_text("a file")
    assert "row 1 (a): field name: --out" in _error([good], tmp_path, out=tmp_path / "out")


def test_csv_and_json_manifests_are_the_same_jobs(videos, tmp_path):
    rows = _rows(videos)
    json_path = _manifest(videos, "same.json")
    csv_path = videos / "same.csv"
    columns = ["name", "features", "keytimes", "reference", "reference-range", "knot_spacing", "focal",
               "no_figures", "bvh_unit", "loss", "output_fps"]
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:  # options by either spelling; true / false for no_figures; empty cells: not given
            o = {k.replace("_", "-"): str(v).lower() if isinstance(v, bool) else v
                 for k, v in r["options"].items()}
            w.writerow([r["name"], r["features"], r["keytimes"], r["reference"]]
                       + [o.get(c.replace("_", "-"), "") for c in columns[4:]])
    a, b = batch.load_manifest(json_path), batch.load_manifest(csv_path)
    assert [j.name for j in a] == [j.name for j in b]
    assert [batch.job_hash(j) for j in a] == [batch.job_hash(j) for j in b]
    assert a[0].features == str(videos / "features_side.json")  # from the manifest's folder
    bad = videos / "bad.csv"
    bad.write_text("name,features,knot_spacing\nx,features_side.json,4,5\n")
    with pytest.raises(MotionreconError, match="line 2: more cells than the header"):
        batch.load_manifest(bad)


def test_the_command_line_checks_first_and_says_how_to_get_dask(videos, tmp_path, monkeypatch, capsys):
    rows = _rows(videos)
    rows[1]["options"]["knot_spacing"] = "x"
    manifest = videos / "bad_option.json"
    manifest.write_text(json.dumps(rows))
    out = tmp_path / "out"
    assert main(["batch", str(manifest), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == (f"motionrecon: error: {manifest}: row 2 (front): field knot_spacing: invalid float value: "
                   "'x'")
    assert not out.exists()
    assert main(["batch", str(_manifest(videos)), "--out", str(out), "--scheduler", "tcp://x:1",
                 "--workers", "2"]) == 1
    assert "--workers: an existing cluster has its own workers" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "distributed", None)  # the extra not installed
    assert main(["batch", str(_manifest(videos)), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'pip install "motionrecon[batch]"' in err
    assert not out.exists()


def test_a_lost_worker_is_retried(videos, client, tmp_path):
    """A worker process that dies under a job: the job runs again elsewhere and succeeds."""
    import threading

    rows = [r for r in _rows(videos, extra=6) if r["name"] != "broken"]
    manifest = videos / "lost.json"
    manifest.write_text(json.dumps(rows))
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("r", batch.run(manifest, tmp_path / "out",
                                                                           client=client)))
    thread.start()
    deadline = time.monotonic() + 60
    victim = None
    while victim is None and time.monotonic() < deadline and thread.is_alive():
        busy = {w: keys for w, keys in client.processing().items() if keys}
        victim = next(iter(busy), None)
        time.sleep(0.01)
    assert victim is not None
    with contextlib.suppress(Exception):  # the worker process ends at once; its nanny restarts it
        client.run(os._exit, 1, workers=[victim])
    thread.join(120)
    assert not thread.is_alive()
    assert [r.status for r in box["r"]] == ["done"] * len(rows), [(r.name, r.error) for r in box["r"]]
    client.wait_for_workers(2, timeout=60)


def test_the_command_line_on_an_existing_scheduler(videos, client, tmp_path, capsys):
    """--scheduler: the jobs run on that cluster, which stays up; exit status 1 for the broken job."""
    rows = [r for r in _rows(videos) if r["name"] in ("side", "broken")]
    manifest = videos / "on_scheduler.csv"
    with open(manifest, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["name", "features", "keytimes", "reference", "reference_range"])
        for r in rows:
            w.writerow([r["name"], r["features"], r["keytimes"], r["reference"], "4.2:5.7"])
    out = tmp_path / "out"
    assert main(["batch", str(manifest), "--out", str(out), "--scheduler", client.scheduler.address]) == 1
    captured = capsys.readouterr()
    assert "2 jobs: 1 done, 0 skipped (finished before), 1 failed" in captured.out
    assert "failed: broken: " + str(videos / "features_broken.json") in captured.out
    assert "batch: 2 jobs on 2 workers" in captured.err
    assert (out / "side" / "motion.bvh").is_file() and (out / "batch_summary.md").is_file()
    # Still there: the batch leaves a cluster it did not start running (on a loaded machine a
    # worker may be between a missed heartbeat and its nanny's restart: wait for it, a closed
    # cluster's workers would not come back).
    assert client.status == "running"
    client.wait_for_workers(2, timeout=60)
    assert len(client.scheduler_info()["workers"]) == 2
    assert main(["batch", str(manifest), "--out", str(out), "--scheduler", client.scheduler.address,
                 "--quiet"]) == 1
    captured = capsys.readouterr()
    assert captured.err == "" and "1 skipped" in captured.out
