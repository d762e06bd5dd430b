"""Run every benchmark and print one table of their headline figures: benchmark, measure, value, target, met?.

Each benchmark script runs as its own subprocess (one after the other, so they
do not compete for the cores) with short settings (``--quick``, the default) or
its own defaults (``--full``); each ends with a ``RESULT [...]`` line
(``bench_result.py``) that this script reads back. A script that fails is a
row saying so; a missed target is a row marked ``no``. Nothing is asserted.

Run from the repository root::

    python benchmarks/run_all.py                 # quick: about 5 min on 2 cores
    python benchmarks/run_all.py --full          # each script's own defaults: about an hour
    python benchmarks/run_all.py --only bandit_vs_simpy,startup --logs /tmp/bench-logs
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, dumps, parse
from line_vs_simpy import machine_facts

__all__ = ["BENCHMARKS", "QUICK", "format_table", "format_value", "main", "run_one"]

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: Every benchmark, in the order run, with its quick settings (``--full`` passes none).
QUICK: dict[str, list[str]] = {
    "bandit_vs_simpy": ["--reps", "1"],
    "bandit_shift": ["--reps", "1", "--bare-hours", "100"],
    "line_vs_simpy": ["--reps", "1", "--hours", "200"],
    "startup": ["--reps", "3"],
    "memory_horizon": ["--quick"],
    "zenoh_bus": ["--reps", "1", "--until", "2h"],
    "agents": ["--reps", "1", "--until", "2h"],
    "campaign_workers": ["--replications", "4", "--until", "4h"],
    "urpp_network": ["--reps", "1", "--slots", "500"],
    "urpp_bandit": ["--until", "2h"],
    "grasp_episodes": ["--episodes", "3"],
    "robot_station": ["--until", "2e5", "--repeat", "3"],
    "calibration": ["--reps", "1", "--targets", "50"],
}
BENCHMARKS = tuple(QUICK)


def format_value(r: Result) -> str:
    """The value with its unit, to a sensible precision (``-`` when missing)."""
    if math.isnan(r.value):
        return "-"
    v = r.value
    text = f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.1f}" if abs(v) >= 100 else f"{v:.3g}"
    if r.unit == "x":
        return f"{text}x"
    return f"{text} {r.unit}".rstrip()


def format_table(results: list[Result]) -> str:
    """The one table: benchmark, measure, value, target, met?, note."""
    head = ("benchmark", "measure", "value", "target", "met?")
    rows = []
    for r in results:
        met = r.met()
        rows.append(
            (
                r.benchmark,
                r.measure,
                format_value(r),
                r.target_text(),
                "-" if met is None else "yes" if met else "no",
                r.note,
            )
        )
    widths = [max(len(head[i]), *(len(row[i]) for row in rows)) if rows else len(head[i]) for i in range(5)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    for row in rows:
        cells = [row[i].rjust(widths[i]) if i == 2 else row[i].ljust(widths[i]) for i in range(5)]
        lines.append(("  ".join(cells) + ("  " + row[5] if row[5] else "")).rstrip())
    return "\n".join(lines)


def run_one(name: str, extra: list[str], logs: Path | None, timeout_s: float | None) -> tuple[list[Result], float]:
    """Run ``benchmarks/<name>.py`` with ``extra`` arguments; return its results and wall seconds."""
    argv = [sys.executable, str(HERE / f"{name}.py"), *extra]
    t0 = time.perf_counter()
    try:
        out = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout_s)
        text, rc = out.stdout + out.stderr, out.returncode
    except subprocess.TimeoutExpired as exc:
        stdout = exc.stdout.decode(errors="replace") if isinstance(exc.stdout, bytes) else exc.stdout or ""
        text, rc = stdout, -1
    wall = time.perf_counter() - t0
    if logs is not None:
        (logs / f"{name}.log").write_text(text, encoding="utf-8")
    results = parse(text)
    if rc != 0 or not results:
        why = "timed out" if rc == -1 else f"exit code {rc}" if rc else "no RESULT line"
        tail = [ln for ln in text.strip().splitlines() if ln.strip()][-1:] or [""]
        results.append(Result(name, "(failed)", math.nan, note=f"{why}: {tail[0][:100]}"))
    return results, wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="short settings (the default)")
    mode.add_argument("--full", action="store_true", help="each benchmark's own defaults")
    parser.add_argument("--only", help="comma-separated benchmarks to run (default: all)")
    parser.add_argument("--skip", default="", help="comma-separated benchmarks not to run")
    parser.add_argument("--logs", type=Path, help="write each benchmark's output to LOGS/<name>.log")
    parser.add_argument("--timeout", type=float, help="seconds per benchmark before it is stopped")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write every result to FILE (JSON)")
    args = parser.parse_args(argv)
    names = args.only.split(",") if args.only else list(BENCHMARKS)
    unknown = sorted(set(names) - set(BENCHMARKS))
    if unknown:
        parser.error(f"unknown benchmarks: {', '.join(unknown)} (known: {', '.join(BENCHMARKS)})")
    names = [n for n in names if n not in set(args.skip.split(","))]
    if args.logs is not None:
        args.logs.mkdir(parents=True, exist_ok=True)
    print("\n".join(machine_facts()))
    print(f"settings: {'full (each script its defaults)' if args.full else 'quick'}\n", flush=True)
    results: list[Result] = []
    t_all = time.perf_counter()
    for name in names:
        extra = [] if args.full else QUICK[name]
        print(f"{name} {' '.join(extra)} ...", end=" ", flush=True)
        rs, wall = run_one(name, extra, args.logs, args.timeout)
        print(f"{wall:.0f} s", flush=True)
        results += rs
    print(f"\nall benchmarks: {time.perf_counter() - t_all:.0f} s\n")
    print(format_table(results))
    if args.json is not None:
        args.json.write_text(dumps(results, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
