"""Peak memory of ``factory run`` against the simulated horizon, and of ``factory report`` on the longest run.

Each measurement is one fresh ``python -c`` wrapper process that starts the
command as its child, waits for it and prints the child's peak resident set
(``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``), so no two measurements'
maxima mix. The wrapper also polls the child's resident set (``/proc``, Linux)
and kills it above ``--max-rss-mib`` (default 4000 MiB), reported as "over".

Measured, with ``--events summary`` (the default of ``factory run``) and
``--out`` a temporary folder:

* the Bandit line (``scenarios/bandit.toml``) at 8 h, 48 h and 720 h: the
  issue's targets are peak(720 h) <= 1.5 x peak(8 h) and peak(720 h) < 500 MiB;
* the 10-station line (``benchmarks/line10.toml``) at 200 h and 2000 h:
  peak(2000 h) <= 1.5 x peak(200 h);
* ``factory report`` and ``factory report --html`` on the longest Bandit
  folder: under 500 MiB.

Printed, never asserted. Run from the repository root::

    python benchmarks/memory_horizon.py                       # 8/48/720 h: about 20 min today
    python benchmarks/memory_horizon.py --quick               # Bandit 8/24 h, line 200/1000 h
    python benchmarks/memory_horizon.py --horizons 8h,48h --line-horizons 200h,2000h
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

__all__ = ["Peak", "factory_command", "horizon_hours", "main", "measure"]

ROOT = Path(__file__).resolve().parents[1]
BANDIT = ROOT / "scenarios" / "bandit.toml"
LINE10 = ROOT / "benchmarks" / "line10.toml"
#: Targets of issue 15 (printed, never asserted).
TARGET_GROWTH = 1.5
TARGET_MIB = 500.0

#: The wrapper: runs argv[2:] as its child, polls its RSS, kills it above argv[1] MiB,
#: prints one JSON line {"maxrss_kib", "over", "rc", "wall_s"}.
WRAPPER = r"""
import json, resource, subprocess, sys, time
limit_kib = float(sys.argv[1]) * 1024
t0 = time.perf_counter()
child = subprocess.Popen(sys.argv[2:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
over = False
status = f"/proc/{child.pid}/status"
while child.poll() is None:
    try:
        with open(status) as f:
            rss = next((int(x.split()[1]) for x in f if x.startswith("VmRSS:")), 0)
    except (OSError, ValueError):
        rss = 0
    if rss > limit_kib:
        over = True
        child.kill()
        break
    time.sleep(0.2)
_, err = child.communicate()
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({"maxrss_kib": peak, "over": over, "rc": child.returncode, "wall_s": wall,
                  "stderr": err.decode(errors="replace")[-2000:]}))
"""


@dataclass(frozen=True)
class Peak:
    """One measured child process."""

    label: str
    mib: float  # peak resident set, MiB (NaN when killed above the guard)
    wall_s: float
    over: bool  # killed above --max-rss-mib
    rc: int  # the child's exit code (a failed child's peak is NaN)
    limit_mib: float = float("inf")  # the guard it ran under

    def text(self) -> str:
        """The peak as text: ``123.4 MiB``, ``over`` or ``failed``."""
        if self.over:
            return f"over {self.limit_mib:g} MiB"
        return f"failed (exit code {self.rc})" if self.rc != 0 else f"{self.mib:7.1f} MiB"

    def note(self) -> str:
        """Why there is no peak, or ``""``."""
        if self.over:
            return f"killed above the guard, {self.limit_mib:g} MiB"
        return f"failed (exit code {self.rc})" if self.rc != 0 else ""


def horizon_hours(text: str) -> float:
    """Hours of a horizon such as ``8h``, ``30d``, ``90m`` or ``7200`` (seconds)."""
    units = {"s": 1 / 3600, "m": 1 / 60, "h": 1.0, "d": 24.0}
    text = text.strip()
    if text and text[-1] in units:
        return float(text[:-1]) * units[text[-1]]
    return float(text) / 3600


def factory_command() -> list[str]:
    """How to start the ``factory`` command with this interpreter."""
    script = Path(sys.executable).with_name("factory")
    return [str(script)] if script.exists() else [sys.executable, "-m", "factory"]


def measure(label: str, argv: list[str], max_rss_mib: float) -> Peak:
    """Peak RSS of ``argv`` run as the child of a fresh wrapper process."""
    out = subprocess.run(
        [sys.executable, "-c", WRAPPER, str(max_rss_mib), *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    )
    facts = json.loads(out.stdout.strip().splitlines()[-1])
    over = bool(facts["over"])
    failed = facts["rc"] != 0 and not over
    mib = float("nan") if over or failed else facts["maxrss_kib"] / 1024
    if failed:
        print(f"  {label}: exit code {facts['rc']}: {facts['stderr'].strip()[-500:]}", file=sys.stderr)
    return Peak(label, mib, float(facts["wall_s"]), over, int(facts["rc"]), max_rss_mib)


def run_peak(scenario: Path, until: str, folder: Path, max_rss_mib: float) -> Peak:
    """Peak of ``factory run SCENARIO --until T --events summary --out FOLDER``."""
    argv = [*factory_command(), "run", str(scenario), "--until", until, "--events", "summary", "--out", str(folder)]
    argv += ["--progress", "never"]
    return measure(f"{scenario.stem} {until}", argv, max_rss_mib)


def ratio(a: Peak, b: Peak) -> float:
    """``a.mib / b.mib`` (NaN if either is missing)."""
    return a.mib / b.mib


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--horizons", default="8h,48h,720h", help="Bandit horizons (default 8h,48h,720h)")
    parser.add_argument("--line-horizons", default="200h,2000h", help="line10 horizons (default 200h,2000h)")
    parser.add_argument("--quick", action="store_true", help="Bandit 8h,24h and line10 200h,1000h only")
    parser.add_argument("--max-rss-mib", type=float, default=4000.0, help="kill a child above this (default 4000)")
    parser.add_argument("--no-report", action="store_true", help="skip factory report on the longest folder")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    bandit_h, line_h = ("8h,24h", "200h,1000h") if args.quick else (args.horizons, args.line_horizons)
    horizons = sorted(bandit_h.split(","), key=horizon_hours)
    line_horizons = sorted(line_h.split(","), key=horizon_hours)
    print("\n".join(machine_facts()))
    print(f"guard: a child above {args.max_rss_mib:g} MiB is killed and reported as over\n")
    results: list[Result] = []
    with tempfile.TemporaryDirectory(prefix="memory-horizon-") as tmp:
        peaks: dict[str, list[Peak]] = {"bandit": [], "line10": []}
        folders: list[Path] = []
        for key, scenario, hs in (("bandit", BANDIT, horizons), ("line10", LINE10, line_horizons)):
            for h in hs:
                folder = Path(tmp) / f"{key}-{h}"
                peak = run_peak(scenario, h, folder, args.max_rss_mib)
                peaks[key].append(peak)
                if key == "bandit" and not peak.over and peak.rc == 0:
                    folders.append(folder)
                print(f"{peak.label:16} peak {peak.text()}  ({peak.wall_s:7.1f} s)", flush=True)
        reports: list[Peak] = []
        if folders and not args.no_report:
            longest = folders[-1]
            cmd = [*factory_command(), "report", str(longest)]
            reports.append(measure(f"report {longest.name}", [*cmd, "--quiet"], args.max_rss_mib))
            html = Path(tmp) / "report.html"
            reports.append(
                measure(f"report --html {longest.name}", [*cmd, "--quiet", "--html", str(html)], args.max_rss_mib)
            )
            for peak in reports:
                print(f"{peak.label:28} peak {peak.text()}  ({peak.wall_s:7.1f} s)", flush=True)
    print()
    for key in ("bandit", "line10"):
        ps = peaks[key]
        if len(ps) < 2:
            continue
        first, last = ps[0], ps[-1]
        h0, h1 = first.label.split()[-1], last.label.split()[-1]
        r = ratio(last, first)
        note = last.note() or first.note()
        if last.over and not first.note():
            note += f": ratio > {last.limit_mib / first.mib:.2f}"
        extra = f", and peak({h1}) < {TARGET_MIB:g} MiB" if key == "bandit" else ""
        print(f"{key}: peak({h1}) / peak({h0}) = {r:.2f} (target <= {TARGET_GROWTH:g}{extra}) {note}")
        results.append(Result("memory_horizon", f"{key} peak {h1} / {h0}", r, "x", TARGET_GROWTH, note=note))
        if key == "bandit":
            results.append(Result("memory_horizon", f"bandit peak {h1}", last.mib, "MiB", TARGET_MIB, note=last.note()))
    for peak in reports:
        name = peak.label.rsplit(" ", 1)[0]
        print(f"{name} on {peak.label.rsplit(' ', 1)[1]}: {peak.text().strip()} (target < {TARGET_MIB:g} MiB)")
        results.append(Result("memory_horizon", f"{name} peak", peak.mib, "MiB", TARGET_MIB, note=peak.note()))
    emit(results, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
