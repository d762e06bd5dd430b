"""Calibration of a 6-axis robot and error compensation per target: wall times.

For a PUMA 560 with an as-built model (1 mm on lengths, 2 mrad on angles), in one
run: the simulated measurement plus Circle Point Analysis identification
(``calibration.calibrate``, 50 um instrument noise), and the revised
Newton-Raphson compensation of 200 reachable targets with the identified model
(``calibration.compensate``). Prints the wall time of a calibration (best of
``--reps``), the compensation time per target, the iterations, and the RMS
position error before and after (the seed's ~40:1).

Run from the repository root::

    python benchmarks/calibration.py
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from factory.robots import calibration, kinematics

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--targets", type=int, default=200)
    add_json_arg(parser)
    args = parser.parse_args(argv)
    print("\n".join(machine_facts()))
    rng = np.random.default_rng(7)
    puma = kinematics.puma560()
    true = puma.perturbed(rng, length_sigma_m=1e-3, angle_sigma_rad=2e-3)
    times = []
    ident = None
    for _ in range(args.reps):
        t0 = time.perf_counter()
        ident = calibration.calibrate(true, nominal=puma, noise_sigma_m=5e-5, rng=np.random.default_rng(1))
        times.append(time.perf_counter() - t0)
    assert ident is not None
    qs = rng.uniform([-1.5, -0.5, 2.5, -1.0, 0.3, -1.0], [1.5, 0.5, 3.5, 1.0, 1.2, 1.0], size=(args.targets, 6))
    before, after, iters, done = [], [], [], 0
    t0 = time.perf_counter()
    for q in qs:
        target = puma.fk(q)
        try:
            comp = calibration.compensate(nominal=puma, calibrated=ident, target=target)
        except (kinematics.SingularConfigurationError, calibration.CompensationError):
            continue
        done += 1
        iters.append(comp.iterations)
        before.append(np.linalg.norm(true.fk(q)[:3, 3] - target[:3, 3]))
        after.append(np.linalg.norm(true.fk(comp.q)[:3, 3] - target[:3, 3]))
    comp_s = (time.perf_counter() - t0) / max(done, 1)
    rms_b = float(np.sqrt(np.mean(np.square(before)))) * 1e3
    rms_a = float(np.sqrt(np.mean(np.square(after)))) * 1e3
    print(f"\ncalibration of a 6-axis robot (measure + identify): best {min(times):.3f} s of {args.reps}")
    print(f"compensation: {comp_s * 1e3:.2f} ms per target ({done} targets, {np.mean(iters):.1f} iterations)")
    print(f"RMS position error: {rms_b:.3f} mm nominal -> {rms_a:.4f} mm compensated ({rms_b / rms_a:.0f}:1)")
    emit(
        [
            Result("calibration", "calibration, best", min(times), "s"),
            Result("calibration", "compensation per target", comp_s * 1e3, "ms"),
            Result("calibration", "RMS error nominal / compensated", rms_b / rms_a, "x", better="higher"),
        ],
        args.json,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
