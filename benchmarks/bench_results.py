"""The one way every benchmark script records its results: the machine it ran on, and the files.

``write_results(stem, data, title, body)`` writes benchmarks/results/STEM.json
(``{"machine": machine(), **data}``) and STEM.md (the title, the machine, then ``body``).
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> dict:
    """Where and with what a run happened: date, CPU, cores and the versions that matter."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import motionrecon

    info = {
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "motionrecon": motionrecon.__version__,
    }
    try:  # a peer of some benchmarks (requirements-bench.txt); absent elsewhere
        import pinocchio

        info["pinocchio"] = pinocchio.__version__
    except ImportError:
        pass
    return info


def write_results(stem: str, data: dict, title: str, body: str, **json_options) -> None:
    """benchmarks/results/STEM.json ({"machine": machine(), **data}) and STEM.md (the title, the
    machine, then ``body``)."""
    info = machine()
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{stem}.json").write_text(json.dumps({"machine": info, **data},
                                                     **{"indent": 1, **json_options}) + "\n")
    (RESULTS / f"{stem}.md").write_text(f"# {title}\n\n{json.dumps(info)}\n\n{body}\n")
