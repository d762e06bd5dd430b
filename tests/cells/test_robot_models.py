"""Robot sub-simulations embedded in robot and placer stations (factory.cells.robotics)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import factory
from factory.cells.robotics.robot_model import RobotModelConfig
from factory.cells.robotics.surrogate import GripTable, load_or_build, table_path

#: Short grip episodes (20 mm lift and transfer) keep the physics runs cheap.
GRIP = "force_n = 1.2, lift_mm = 20, transfer_mm = 20, retries = 1"

ROBOT = """
[scenario]
name = "robot"
until = "{until}"
[[sources]]
name = "src"
part = "p"
interarrival = "10s"
to = "R07"
[[stations]]
name = "R07"
kind = "robot"
cycle = "5s"
{failures}
robot_model = {{ {model}, cache_dir = "{cache}" }}
to = "out"
[[sinks]]
name = "out"
{faults}
"""

PLACER = """
[scenario]
name = "placer"
until = "{until}"
[[sources]]
name = "boards"
part = "board"
interarrival = "20s"
to = "P1"
[[stations]]
name = "P1"
kind = "placer"
cycle = "1s"
places = [{{ part = "A", qty = 4 }}]
feeders = [{{ part = "A", capacity = 100000 }}]
{extra}
to = "out"
[[sinks]]
name = "out"
"""


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One surrogate cache for the module (the tables are built once)."""
    return tmp_path_factory.mktemp("surrogates")


def robot(
    cache: Path, model: str, until: str = "1000s", failures: str = "", faults: str = "", seed: int = 1
) -> factory.RunResult:
    text = ROBOT.format(until=until, model=model, cache=cache.as_posix(), failures=failures, faults=faults)
    return factory.run(factory.loads_scenario(text), seed=seed)


def row(res: factory.RunResult, name: str = "R07") -> dict[str, float]:
    return {str(k): v for k, v in res.stations.loc[name].to_dict().items()}


# -- configuration -------------------------------------------------------------------------------------------
def test_placement_ppm_with_a_robot_model_is_a_scenario_error(cache: Path) -> None:
    extra = f'placement_ppm = 100\nrobot_model = {{ cache_dir = "{cache.as_posix()}" }}'
    with pytest.raises(factory.ScenarioError, match=r"placement_ppm: placement_ppm cannot be given with robot_model"):
        factory.loads_scenario(PLACER.format(until="100s", extra=extra))


def test_gripper_faults_with_a_robot_model_and_unknown_modes_are_errors(cache: Path) -> None:
    text = ROBOT.format(until="1s", model=GRIP, cache=cache, failures="gripper = { drop = 0.1 }", faults="")
    with pytest.raises(factory.ScenarioError, match=r"gripper: gripper faults cannot be given"):
        factory.loads_scenario(text)
    text = ROBOT.format(until="1s", model=GRIP + ', replace_on = ["arm"]', cache=cache, failures="", faults="")
    with pytest.raises(factory.ScenarioError, match=r"robot_model\.replace_on\[0\]: no failure mode 'arm'"):
        factory.loads_scenario(text)
    with pytest.raises(factory.ScenarioError, match=r"robot_model\.programming"):
        factory.loads_scenario(
            ROBOT.format(until="1s", model='programming = "nope"', cache=cache, failures="", faults="")
        )


# -- proofs ----------------------------------------------------------------------------------------------------
def test_offline_calibration_lowers_the_placement_defect_rate(cache: Path) -> None:
    rates: dict[str, list[float]] = {"offline-nominal": [], "offline-calibrated": []}
    for seed in range(4):
        for mode in rates:
            model = f'programming = "{mode}", {GRIP}, place_tolerance_mm = 1.0, cache_dir = "{cache.as_posix()}"'
            res = factory.run(
                factory.loads_scenario(PLACER.format(until="4000s", extra=f"robot_model = {{ {model} }}")), seed=seed
            )
            r = row(res, "P1")
            rates[mode].append(r["robot_place_defects"] / r["robot_ops"])
            assert r["robot_ops"] == r["placed"]
    nominal, calibrated = np.mean(rates["offline-nominal"]), np.mean(rates["offline-calibrated"])
    # the nominal model is ~1.3 mm off (accuracy); calibrated and compensated it is ~0.03 mm off
    assert nominal > 0.5 and calibrated < 0.01


def tost(a: np.ndarray, b: np.ndarray, margin: float, alpha: float = 0.05) -> tuple[bool, float]:
    """Paired two one-sided tests of |mean(a - b)| < margin: (equivalent, p value)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    n, mean = len(d), float(d.mean())
    se = float(d.std(ddof=1)) / math.sqrt(n)
    if se == 0:
        return abs(mean) < margin, 0.0 if abs(mean) < margin else 1.0
    p_low = 1 - stats.t.cdf((mean + margin) / se, n - 1)
    p_high = stats.t.cdf((mean - margin) / se, n - 1)
    p = float(max(p_low, p_high))
    return p < alpha, p


def drop_rates(cache: Path, fidelity: str, seeds: range) -> np.ndarray:
    out = []
    for seed in seeds:
        r = row(robot(cache, f'fidelity = "{fidelity}", {GRIP}', until="400s", seed=seed))
        out.append(r["robot_drops"] / r["robot_grip_attempts"])
    return np.array(out)


#: TOST margin on the drop rate per grasp (absolute): 0.03 (3 percentage points).
MARGIN = 0.03


@pytest.mark.timeout(300)
def test_surrogate_and_physics_are_equivalent_and_a_biased_table_is_not(cache: Path, tmp_path: Path) -> None:
    seeds = range(8)
    physics = drop_rates(cache, "physics", seeds)
    surrogate = drop_rates(cache, "surrogate", seeds)
    assert 0.05 < physics.mean() < 0.4  # the KPI is not trivial
    ok, p = tost(physics, surrogate, MARGIN)
    assert ok, (physics, surrogate, p)
    # a deliberately biased table: 0.1 of the held probability moved to dropped
    cfg = RobotModelConfig.model_validate({"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "retries": 1})
    src = table_path(cfg.grip_spec(), cache)
    biased_dir = tmp_path / "biased"
    biased_dir.mkdir()
    shutil.copy(src, biased_dir / src.name)
    table = load_or_build(cfg.grip_spec(), biased_dir)
    shift = np.minimum(table.probs[..., 0], 0.1)
    table.probs = table.probs.copy()
    table.probs[..., 0] -= shift
    table.probs[..., 1] += shift
    table.save(biased_dir / src.name)
    assert GripTable.load(biased_dir / src.name, table.key) is not None
    biased = drop_rates(biased_dir, "surrogate", seeds)
    ok, p = tost(physics, biased, MARGIN)
    assert not ok, (physics, biased, p)


def test_tables_are_cached_by_the_hash_of_the_physics(cache: Path) -> None:
    cfg = RobotModelConfig.model_validate({"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "retries": 1})
    robot(cache, GRIP, until="20s")
    path = table_path(cfg.grip_spec(), cache)
    assert path.exists() and path.suffix == ".npz"
    assert load_or_build(cfg.grip_spec(), cache) is load_or_build(cfg.grip_spec(), cache)
    other = RobotModelConfig.model_validate({"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "mu": 0.6})
    assert other.grip_spec().key() != cfg.grip_spec().key()
    assert cfg.model_copy(update={"retries": 3}).grip_spec().key() == cfg.grip_spec().key()


# -- replacement, faults, determinism -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("programming", "column", "low", "high"),
    [("taught", "robot_reteach_s", 1200.0, 1800.0), ("offline-calibrated", "robot_calibration_s", 600.0, 600.0)],
)
def test_a_replaced_robot_is_retaught_or_calibrated(
    cache: Path, programming: str, column: str, low: float, high: float
) -> None:
    failures = 'failures = { name = "arm", ttf = "3000s", ttr = "100s" }'
    model = f'programming = "{programming}", replace_on = ["arm"], {GRIP}'
    res = robot(cache, model, until="5000s", failures=failures)
    r = row(res)
    assert r["robot_replacements"] == 1
    assert low <= r[column] <= high
    assert r["setup_share"] * 5000 == pytest.approx(r[column], rel=1e-9)
    ev = res.events
    prog = ev[ev["kind"] == "robot-program"]
    assert len(prog) == 1 and prog["time_s"].iloc[0] > 3100


def test_gripper_wear_raises_drops_and_miscalibration_the_placement_error(cache: Path) -> None:
    base = row(robot(cache, GRIP, until="2000s"))
    wear = 'target = "cells/R07"\nat = "0s"\nduration = "2000s"'
    worn = row(robot(cache, GRIP, until="2000s", faults=f'[[faults]]\nkind = "gripper-wear"\n{wear}'))
    assert worn["robot_drops"] > base["robot_drops"] + 20
    drift = row(
        robot(
            cache,
            GRIP,
            until="2000s",
            faults=f'[[faults]]\nkind = "miscalibration"\n{wear}\nparams = {{ length_sigma_mm = 0.5 }}',
        )
    )
    assert base["robot_place_error_p95_mm"] < 0.1 < drift["robot_place_error_p50_mm"]
    assert drift["robot_place_defects"] > base["robot_place_defects"]


def test_same_seed_same_digest_and_an_offline_nominal_program_misses_by_millimetres(cache: Path) -> None:
    # (surrogate mode; that physics and surrogate agree is test_surrogate_and_physics_are_equivalent...)
    a = robot(cache, f'{GRIP}, insertion = true, insert_depth_mm = 10, programming = "offline-nominal"', "300s")
    b = robot(cache, f'{GRIP}, insertion = true, insert_depth_mm = 10, programming = "offline-nominal"', "300s")
    assert a.digest() == b.digest()
    r = row(a)
    # programmed on the nominal model: the as-built errors (0.5 mm, 1 mrad per link) put the part
    # millimetres off, far beyond the 0.02 mm repeatability
    assert r["robot_ops"] > 0 and 0.5 < r["robot_place_error_p50_mm"] < 5.0
    assert r["robot_lost"] == r["parts_scrapped"]


# -- the surrogate's vectorised fast path ------------------------------------------------------------------------
def test_cumulative_lookup_matches_the_outcome_probabilities(cache: Path) -> None:
    cfg = RobotModelConfig.model_validate({"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "retries": 1})
    robot(cache, GRIP, until="20s")  # builds the table
    table = load_or_build(cfg.grip_spec(), cache)
    rng = np.random.default_rng(3)
    n = 500
    mass = rng.uniform(0.085, 0.115, n)  # also beyond the table's range (clamped)
    mu = rng.uniform(0.2, 0.8, n)
    for force in (rng.uniform(0.3, 1.3, n), np.full(n, 1.2)):
        p, dur = table.lookup(mass, mu, force)
        cum = table.lookup_cum(mass, mu, force)
        np.testing.assert_allclose(cum[:, 0], p[:, 0], atol=1e-12)
        np.testing.assert_allclose(cum[:, 1], p[:, 0] + p[:, 1], atol=1e-12)
        np.testing.assert_allclose(cum[:, 2], dur, rtol=1e-12)
        assert np.all(cum[:, 0] <= cum[:, 1])
    scalar = table.lookup_cum(mass, mu, 1.2)  # one force for all: the corners of weight 0 are left out
    np.testing.assert_allclose(scalar, table.lookup_cum(mass, mu, np.full(n, 1.2)), atol=1e-12)


def test_operate_and_place_hand_out_the_same_outcomes(cache: Path) -> None:
    from factory.cells.robotics.subsim import RobotSubsim

    cfg = RobotModelConfig.model_validate(
        {"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "retries": 1, "wear_per_op": 2e-4, "cache_dir": str(cache)}
    )
    gt = load_or_build(cfg.grip_spec(), cache)
    subs = [RobotSubsim(factory.Simulation(5), "cells/R07", cfg, gt) for _ in range(2)]
    one, many = subs
    outs = []
    bad = extra = 0.0
    for k in range(1500):  # crosses a block; a fault and a wear reset in the middle (outcomes made again)
        if k == 700:
            for s in subs:
                s.set_loss("f", 0.3)
        if k == 1100:
            for s in subs:
                s.reset_wear()
        outs.append(one.operate())
        if k % 4 == 3:
            b, x = many.place(4)
            bad += b
            extra += x
    assert all(isinstance(o.grip, str) and o.grip in ("held", "dropped", "crushed") for o in outs)
    assert bad == sum(o.defect for o in outs)
    assert extra == pytest.approx(sum(o.extra_s for o in outs), rel=1e-12)
    np.testing.assert_array_equal(one.errors, many.errors)  # reading the errors folds the counters in
    for name in ("ops", "attempts", "drops", "repicks", "lost", "defects"):
        assert getattr(one, name) == getattr(many, name), name
    assert one.ops == 1500 and one.drops > 0
    assert one.wear == pytest.approx(many.wear)


def test_outcomes_do_not_depend_on_how_often_they_are_worked_out(cache: Path) -> None:
    """Re-picks take their random inputs by slot (operation by operation), so working the outcomes out
    again (as a state change does) for an unchanged state changes none of them."""
    from factory.cells.robotics.outcomes import BLOCK
    from factory.cells.robotics.subsim import RobotSubsim

    cfg = RobotModelConfig.model_validate(
        {"force_n": 1.2, "lift_mm": 20, "transfer_mm": 20, "retries": 2, "cache_dir": str(cache)}
    )
    gt = load_or_build(cfg.grip_spec(), cache)
    for call in ("operate", "place"):
        plain, redone = (RobotSubsim(factory.Simulation(9), "cells/R07", cfg, gt) for _ in range(2))
        got: list[list[object]] = [[], []]
        for k in range(BLOCK + 1000):  # crosses a block
            if k % 7 == 3:
                redone.set_loss("none", None)  # ends a fault that never began: the same state
            for sub, out in zip((plain, redone), got, strict=True):
                if call == "operate":
                    o = sub.operate()
                    out.append(o._replace(error_m=None) if math.isnan(o.error_m) else o)  # nan != nan
                else:  # running sums from another start: the same up to rounding
                    bad, extra = sub.place(1)
                    out.append((bad, round(extra, 9)))
        assert got[0] == got[1]
        np.testing.assert_array_equal(plain.errors, redone.errors)  # reading the errors folds the counters in
        for name in ("attempts", "drops", "repicks", "lost", "crushes", "defects"):
            assert getattr(plain, name) == getattr(redone, name), name
        assert plain.repicks > 500
        if call == "operate":
            assert any(getattr(o, "attempts", 0) == 3 for o in got[0])  # some re-picks dropped again


@pytest.mark.parametrize("fidelity", ["surrogate", "physics"])
def test_placement_error_norm_has_the_distribution_of_three_noise_draws(cache: Path, fidelity: str) -> None:
    """Without insertion the error's norm is drawn from 2 numbers (the noise along the systematic error,
    and s^2 chi-square(2) across it); its distribution must be that of |systematic + N(0, s^2 I3)|, the
    3-draw form, at every target (two-sample Kolmogorov-Smirnov against a direct Monte Carlo)."""
    from factory.cells.robotics.subsim import RobotSubsim

    rep_mm = 1.0  # as large as the systematic error (about 1.3 mm, offline-nominal): both parts matter
    cfg = RobotModelConfig.model_validate(
        {
            "force_n": 3.0,
            "lift_mm": 20,
            "transfer_mm": 20,
            "retries": 0,
            "mu_sigma": 0.0,
            "programming": "offline-nominal",
            "repeatability_mm": rep_mm,
            "fidelity": fidelity,
            "cache_dir": str(cache),
        }
    )
    gt = load_or_build(cfg.grip_spec(), cache) if fidelity == "surrogate" else None
    sub = RobotSubsim(factory.Simulation(11), "cells/R07", cfg, gt)
    n = 6000 if fidelity == "surrogate" else 200
    outs = [sub.operate() for _ in range(n)]
    got = np.array([o.error_m for o in outs if o.grip == "held"]) * 1e3
    assert len(got) > 0.9 * n
    np.testing.assert_array_equal(np.sort(got), np.sort(sub.errors))
    rng = np.random.default_rng(12345)
    sys_mm = sub.arm.sys_dp * 1e3
    direct = np.linalg.norm(sys_mm[rng.integers(0, len(sys_mm), 40000)] + rng.normal(0, rep_mm, (40000, 3)), axis=1)
    assert stats.ks_2samp(got, direct).pvalue > 0.01
    # the test can tell: without the across part (noise along the error only) the norms differ
    along_only = np.abs(
        np.linalg.norm(sys_mm[rng.integers(0, len(sys_mm), 40000)], axis=1) + rng.normal(0, rep_mm, 40000)
    )
    if fidelity == "surrogate":
        assert stats.ks_2samp(got, along_only).pvalue < 1e-6
