"""Sum the fuzz runs of fuzz/runs.tsv (scripts/fuzz.sh) per target into fuzz/results.md.

    .venv/bin/python scripts/fuzz_report.py
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    runs = defaultdict(lambda: [0, 0, 0])  # executions, seconds, runs
    with open(ROOT / "fuzz" / "runs.tsv", newline="") as f:
        for row in csv.DictReader(f, delimiter="\t"):
            r = runs[row["target"]]
            r[0] += int(row["executions"])
            r[1] += int(row["seconds"])
            r[2] += 1
    lines = ["# Fuzzing: what has run (scripts/fuzz.sh; summed from fuzz/runs.tsv by scripts/fuzz_report.py)",
             "", "Each row: one target, every run of it so far, on the 2-core machines (one target per "
                 "core);",
             "a run stops at its first crash, hang or memory blow-up, so a run listed here found none.", "",
             "| target | runs | executions | hours | executions / s |", "|---|---:|---:|---:|---:|"]
    for name in sorted(runs):
        e, s, n = runs[name]
        lines.append(f"| {name} | {n} | {e:,} | {s / 3600:.2f} | {e / max(s, 1):,.0f} |")
    (ROOT / "fuzz" / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
