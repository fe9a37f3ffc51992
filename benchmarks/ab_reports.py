"""Two batch runs of the same scans compared report by report: which decisions and measurements changed.

    PYTHONPATH=/tmp/old/src manholescan batch SCANS --out /tmp/run_old
    PYTHONPATH=src manholescan batch SCANS --out /tmp/run_new
    python benchmarks/ab_reports.py /tmp/run_old /tmp/run_new

Each run's ``reports/*.json`` are read and compared with what can differ between two runs of the same
result left out (timings, the file's path, the versions, the parameters block); floats are compared
to 9 decimals. Prints one line per report that differs (its first differing fields) and a count;
exits 1 when any differs, so a refactoring that should change nothing can be checked by it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

IGNORED = {"timings_ms", "parameters", "versions", "version", "file"}


def comparable(value):
    """The report without what differs between runs of the same result (timings, paths, versions)."""
    if isinstance(value, dict):
        return {k: comparable(v) for k, v in value.items() if k not in IGNORED}
    if isinstance(value, list):
        return [comparable(v) for v in value]
    if isinstance(value, float):
        return round(value, 9)
    return value


def differences(a, b, where: str = "") -> list[str]:
    """Paths (``objects[0].height_cm``) at which two comparable reports differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += differences(a.get(key), b.get(key), f"{where}.{key}" if where else key)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [where or "report"]


def compare(old: Path, new: Path) -> tuple[int, list[str]]:
    """(reports compared, one line per report that differs or is missing in ``new``)."""
    lines, n = [], 0
    for path in sorted((old / "reports").glob("*.json")):
        n += 1
        other = new / "reports" / path.name
        if not other.exists():
            lines.append(f"{path.name}: missing in {new}")
            continue
        changed = differences(comparable(json.loads(path.read_text())), comparable(json.loads(other.read_text())))
        if changed:
            lines.append(f"{path.name}: {', '.join(changed[:4])}{' ...' if len(changed) > 4 else ''}")
    return n, lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("old", type=Path, help="a batch output folder (with reports/)")
    parser.add_argument("new", type=Path, help="another batch output folder of the same scans")
    args = parser.parse_args(argv)
    for folder in (args.old, args.new):
        if not (folder / "reports").is_dir():
            print(f"ab_reports.py: error: {folder}: no reports/ folder (a `manholescan batch --out` folder)",
                  file=sys.stderr)
            return 2
    n, lines = compare(args.old, args.new)
    print("\n".join(lines + [f"{n} reports, {len(lines)} differ"]))
    return 1 if lines else 0


if __name__ == "__main__":
    raise SystemExit(main())
