"""The drilling cell: sensor-guided robotic drilling of airframe panels (`kind = "drilling"`).

After the seed paper on robotic drilling: the hole locations come from a CAD
database; a robot-held position sensor (a stem inserted in each template hole,
0.0001 in resolution) measures how far each actual hole lies from its database
location, the robot corrects its pose and records it, then drills all recorded
poses. One part is one panel of ``rows x holes_per_row`` holes at ``pitch_mm``.

Deviation model (per panel, per axis x and y, millimetres). Hole ``j`` of a row
lies at ``u = j / (holes_per_row - 1)`` along it (0 at the first hole, 1 at the
last). Its actual position deviates from the database by a smooth row trend plus
an independent residual::

    d = a * s(u) + e,   a ~ Normal(0, trend_mm) per row and axis,  e ~ Normal(0, residual_mm)

with the trend shape ``s`` (``trend_shape``): ``offset`` 1, ``linear`` u (the
template turned or stretched against the CAD frame), ``bow`` 4u(1 - u) (a panel
sagging between supports), ``sine`` sin(2 pi u). The sensor reads ``d + m``
(``m ~ Normal(0, sensor_mm)``); the robot returns to a recorded pose within its
repeatability (``Normal(0, repeatability_mm)`` per axis).

Cycle of one panel: ``load`` (optional), ``teach`` (three fixture points set the
fixture frame), then per measured hole ``measure`` (insert the stem, sample the
sensor, drive the deviation to zero, record: about 2 s in the seed). Two
limiters act on the sensor reading ``r = |d + m|``:

* soft limiter, ``soft_limit_mm < r <= hard_limit_mm``: the preprogrammed path is
  modified (``path`` seconds more; counted in ``soft_limit_corrections``);
* hard limiter, ``r > hard_limit_mm``: beyond the sensor's range; the robot stops
  and the operator is called: the server breaks down (failure mode ``operator``,
  :func:`factory.cells.core.downtime.breakdown`) for ``operator_repair`` seconds,
  waiting for a member of ``operator_crew`` if one is named (down-waiting-repair,
  then down-in-repair), and the operator guides the stem into the hole
  (counted in ``operator_calls``).

Then every hole is drilled (``drill`` seconds each). With ``interpolation`` only
``measured_per_row`` holes per row (evenly spaced, both ends included) are
measured; a least-squares polynomial of ``degree`` in ``u`` through their
readings predicts the others (the limiters see only the measured holes).

Hole position error: ``|recorded - actual + repeatability|``: for a measured hole
it is the sensor noise plus the repeatability; for an interpolated one the fit's
prediction error plus the repeatability. A hole whose error exceeds
``tolerance_mm`` (default the seed's 0.001 in stem clearance) is a defect on the
panel; every hole is one defect opportunity (DPMO).

Random streams: ``cells/<name>/holes/trend``, ``.../holes/residual``,
``.../holes/sensor``, ``.../holes/repeatability`` (all drawn for every hole of
every panel, measured or not: common random numbers between variants with and
without interpolation) and the times ``cells/<name>/load``, ``/teach``,
``/measure``, ``/path``, ``/drill``; the operator's time is drawn from
``<server>/failures/operator/ttr``.

The theory of the model is in :func:`expected_operator_calls`,
:func:`expected_soft_corrections`, :func:`expected_interpolation_mse` and
:func:`mean_panel_time`.

>>> cfg = DrillingConfig(name="d1")
>>> cfg.holes_per_panel, cfg.measured_holes_per_panel
(80, 80)
>>> round(expected_soft_corrections(cfg), 2), round(expected_operator_calls(cfg), 4)  # per panel
(3.18, 0.0077)
>>> round(mean_panel_time(cfg), 1)  # 30 + 80 x (2 + 6) + 3.18 x 1 + 0.0077 x 300 s
675.5
>>> fast = DrillingConfig(name="d2", interpolation={"measured_per_row": 4})
>>> fast.measured_holes_per_panel, [int(j) for j in measured_indices(fast)]
(16, [0, 6, 13, 19])
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Annotated, Any, Literal

import numpy as np
import simpy
from numpy.typing import NDArray
from pydantic import Field, model_validator

from ...config import (
    MAX_REAL,
    Config,
    Dist,
    Name,
    Real,
    SmallCount,
    Units,
    bound_text,
    config_error,
)
from ...sim.distributions import Distribution, Fixed
from ...sim.part import Part
from ...sim.simulation import Simulation
from ..core.control import begin_operation
from ..core.downtime import breakdown
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, Ref, register_node_kind
from ..core.queues import Queue
from ..core.server import Server

__all__ = [
    "MAX_HOLES",
    "TREND_SHAPES",
    "Drilling",
    "DrillingConfig",
    "InterpolationConfig",
    "cad_holes",
    "expected_interpolation_mse",
    "expected_operator_calls",
    "expected_soft_corrections",
    "hole_u",
    "interpolation_matrix",
    "mean_panel_time",
    "measured_indices",
    "trend_shape",
]

#: Shapes of the deviation trend along a row, ``s(u)`` for ``u`` in [0, 1].
TREND_SHAPES = ("offset", "linear", "bow", "sine")


#: Most holes on a panel (``rows x holes_per_row``).
MAX_HOLES = 10**6

#: A length in millimetres, 0 to 1e12.
Millimetres = Annotated[float, Real(0.0, MAX_REAL, what="length in mm", unit="mm", noun="number")]
#: A length in millimetres, > 0 and at most 1e12.
PositiveMillimetres = Annotated[float, Real(0.0, MAX_REAL, above=True, what="length in mm", unit="mm", noun="number")]


class InterpolationConfig(Config):
    """Interpolation along rows (``interpolation = { measured_per_row = 4, degree = 1 }``)."""

    doc_title = "drilling interpolation"

    measured_per_row: Units = Field(
        4, description="Holes measured per row, evenly spaced with both ends; the others are predicted."
    )
    degree: SmallCount = Field(
        1, description="Degree of the least-squares polynomial fitted along the row (1: a line)."
    )


class DrillingConfig(EquipmentConfig):
    """A sensor-guided robotic drilling cell (`kind = "drilling"`): one part is one panel."""

    doc_title = "drilling"

    kind: Literal["drilling"] = "drilling"
    rows: Units = Field(4, description="Rows of holes on a panel (at most 1e6 holes in all).")
    holes_per_row: Units = Field(20, description="Holes in each row.")
    pitch_mm: PositiveMillimetres = Field(25.4, description="Hole pitch along a row in the CAD hole list, mm.")
    row_spacing_mm: PositiveMillimetres = Field(50.8, description="Distance between rows in the CAD hole list, mm.")
    trend_mm: Millimetres = Field(
        0.25,
        description="Standard deviation of a row's trend amplitude per axis, mm (drawn per row and panel).",
    )
    trend_shape: Literal["offset", "linear", "bow", "sine"] = Field(
        "linear",
        description="Shape s(u) of the trend along a row (u = 0 first hole, 1 last): 1, u, 4u(1-u), sin(2 pi u).",
    )
    residual_mm: Millimetres = Field(
        0.1, description="Standard deviation of each hole's independent residual per axis, mm."
    )
    sensor_mm: Millimetres = Field(
        0.00254, description="Standard deviation of the sensor's reading per axis, mm (0.0001 in resolution)."
    )
    repeatability_mm: Millimetres = Field(
        0.005, description="Standard deviation of the robot's return to a recorded pose per axis, mm."
    )
    tolerance_mm: PositiveMillimetres = Field(
        0.0254, description="A hole off by more than this is a defect, mm (0.001 in stem clearance)."
    )
    soft_limit_mm: PositiveMillimetres = Field(
        0.5, description="Sensor reading beyond which the preprogrammed path is modified, mm."
    )
    hard_limit_mm: PositiveMillimetres = Field(
        1.0, description="Sensor reading beyond which the robot stops and calls the operator (sensor range), mm."
    )
    load: Dist | None = Field(None, description="Time to load and unload a panel on the fixture, seconds.")
    teach: Dist = Field(
        default_factory=lambda: Fixed(30.0), description="Time to teach the three fixture points, seconds."
    )
    measure: Dist = Field(
        default_factory=lambda: Fixed(2.0),
        description="Time per measured hole: stem insertion, sensor sample, correction, record, seconds.",
    )
    path: Dist = Field(
        default_factory=lambda: Fixed(1.0), description="Extra time of a soft-limit path modification, seconds."
    )
    drill: Dist = Field(default_factory=lambda: Fixed(6.0), description="Time to move to and drill one hole, seconds.")
    operator_repair: Dist = Field(
        default_factory=lambda: Fixed(300.0),
        description="Time the operator needs at a hard-limit stop once there, seconds (distribution).",
    )
    operator_crew: Name | None = Field(
        None, description="Crew the operator comes from (`[crews.<name>]`, waited for); none = at once."
    )
    interpolation: InterpolationConfig | None = Field(
        None, description="Measure only some holes per row and interpolate (see *drilling interpolation*)."
    )

    @model_validator(mode="after")
    def _check(self) -> DrillingConfig:
        if not self.soft_limit_mm < self.hard_limit_mm:
            raise config_error(
                f"soft limit {self.soft_limit_mm:g} mm is not below the hard limit {self.hard_limit_mm:g} mm "
                "(expected soft_limit_mm < hard_limit_mm)",
                sub="soft_limit_mm",
            )
        if self.holes_per_panel > MAX_HOLES:
            raise config_error(
                f"{self.rows} rows of {self.holes_per_row} holes make {self.holes_per_panel} holes "
                f"(expected at most {bound_text(MAX_HOLES)} holes on a panel)",
                sub="holes_per_row",
            )
        ip = self.interpolation
        if ip is not None:
            if ip.measured_per_row > self.holes_per_row:
                raise config_error(
                    f"got {ip.measured_per_row} (expected at most holes_per_row = {self.holes_per_row})",
                    sub="interpolation.measured_per_row",
                )
            if ip.measured_per_row < ip.degree + 1:
                raise config_error(
                    f"got {ip.measured_per_row} (expected at least degree + 1 = {ip.degree + 1} holes to fit)",
                    sub="interpolation.measured_per_row",
                )
        return self

    def references(self) -> list[Ref]:
        refs = super().references()
        if self.operator_crew is not None:
            refs.append((("operator_crew",), "crew", self.operator_crew))
        return refs

    @property
    def holes_per_panel(self) -> int:
        """Holes drilled in one panel."""
        return self.rows * self.holes_per_row

    @property
    def measured_holes_per_panel(self) -> int:
        """Holes measured with the sensor in one panel."""
        return self.rows * len(measured_indices(self))

    def mean_operation_s(self) -> float:
        """Mean time per panel, seconds (see :func:`mean_panel_time`; for capacity tables)."""
        return mean_panel_time(self)


# -- the model's geometry and theory --------------------------------------------
def hole_u(holes_per_row: int) -> NDArray[np.float64]:
    """Position ``u`` of each hole along its row, 0 (first) to 1 (last)."""
    if holes_per_row == 1:
        return np.zeros(1)
    return np.arange(holes_per_row, dtype=float) / (holes_per_row - 1)


def trend_shape(shape: str, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """The trend shape ``s(u)`` (see :data:`TREND_SHAPES`).

    >>> trend_shape("bow", np.array([0.0, 0.5, 1.0])).tolist()
    [0.0, 1.0, 0.0]
    """
    if shape == "offset":
        return np.ones_like(u)
    if shape == "linear":
        return u.copy()
    if shape == "bow":
        return 4.0 * u * (1.0 - u)
    if shape == "sine":
        return np.sin(2.0 * np.pi * u)
    raise ValueError(f"unknown trend shape {shape!r} (expected one of {', '.join(TREND_SHAPES)})")


def cad_holes(cfg: DrillingConfig) -> NDArray[np.float64]:
    """The CAD hole list: ``(rows, holes_per_row, 2)`` nominal x, y positions, mm."""
    x = np.arange(cfg.holes_per_row, dtype=float) * cfg.pitch_mm
    y = np.arange(cfg.rows, dtype=float) * cfg.row_spacing_mm
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), axis=-1)


def measured_indices(cfg: DrillingConfig) -> NDArray[np.int64]:
    """Indices of the holes of a row that the sensor measures (all without interpolation)."""
    n = cfg.holes_per_row
    ip = cfg.interpolation
    if ip is None or ip.measured_per_row >= n:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, ip.measured_per_row)).astype(np.int64))


def interpolation_matrix(cfg: DrillingConfig) -> NDArray[np.float64]:
    """``(holes_per_row, measured)`` matrix ``P``: positions of a row = ``P @ readings``.

    Rows of measured holes pick their own reading; the others hold the least-squares
    polynomial fit of ``interpolation.degree`` in ``u`` through the readings.
    """
    n = cfg.holes_per_row
    idx = measured_indices(cfg)
    k = len(idx)
    P = np.zeros((n, k))
    if cfg.interpolation is not None and k < n:
        u = hole_u(n)
        X = np.vander(u, cfg.interpolation.degree + 1, increasing=True)
        P[:] = X @ np.linalg.pinv(X[idx])
    P[idx] = np.eye(k)
    return P


def _reading_variance(cfg: DrillingConfig) -> NDArray[np.float64]:
    """Variance per axis of the sensor reading at each hole of a row, mm^2."""
    s = trend_shape(cfg.trend_shape, hole_u(cfg.holes_per_row))
    return cfg.trend_mm**2 * s**2 + cfg.residual_mm**2 + cfg.sensor_mm**2


def _exceed(limit: float, var: NDArray[np.float64]) -> NDArray[np.float64]:
    # The reading is a zero-mean isotropic 2-D Gaussian: its length is Rayleigh.
    with np.errstate(divide="ignore"):
        return np.where(var > 0, np.exp(-(limit**2) / (2.0 * np.where(var > 0, var, 1.0))), 0.0)


def expected_operator_calls(cfg: DrillingConfig) -> float:
    """Expected hard-limit stops per panel: ``rows x sum_j P(|d_j + m_j| > hard_limit_mm)``
    over the measured holes ``j``, with ``P = exp(-h^2 / 2 v_j)`` (Rayleigh) and
    ``v_j = trend_mm^2 s(u_j)^2 + residual_mm^2 + sensor_mm^2``."""
    var = _reading_variance(cfg)[measured_indices(cfg)]
    return float(cfg.rows * _exceed(cfg.hard_limit_mm, var).sum())


def expected_soft_corrections(cfg: DrillingConfig) -> float:
    """Expected soft-limit path modifications per panel (readings between the limits)."""
    var = _reading_variance(cfg)[measured_indices(cfg)]
    return float(cfg.rows * (_exceed(cfg.soft_limit_mm, var) - _exceed(cfg.hard_limit_mm, var)).sum())


def expected_interpolation_mse(cfg: DrillingConfig) -> float:
    """Mean over the interpolated holes of ``E |position error|^2``, mm^2 (NaN if none).

    Per axis, for a hole ``j`` predicted as ``p_j . (d + m)`` from the measured holes:
    ``trend_mm^2 (s_j - p_j . s)^2 + residual_mm^2 (1 + |p_j|^2) + sensor_mm^2 |p_j|^2
    + repeatability_mm^2``; times 2 axes. The first term is the fit's bias against the row
    trend (0 when the polynomial can follow the shape), the others its variance.
    """
    idx = measured_indices(cfg)
    free = np.setdiff1d(np.arange(cfg.holes_per_row), idx)
    if free.size == 0:
        return math.nan
    P = interpolation_matrix(cfg)[free]
    s = trend_shape(cfg.trend_shape, hole_u(cfg.holes_per_row))
    bias = s[free] - P @ s[idx]
    lev = (P**2).sum(axis=1)
    per_axis = (
        cfg.trend_mm**2 * bias**2 + cfg.residual_mm**2 * (1.0 + lev) + cfg.sensor_mm**2 * lev + cfg.repeatability_mm**2
    )
    return float(2.0 * per_axis.mean())


def mean_panel_time(cfg: DrillingConfig) -> float:
    """Mean time per panel without failures or waiting for an operator, seconds:
    load + teach + measured x measure + soft x path + calls x operator_repair + holes x drill."""
    load = cfg.load.mean if cfg.load is not None else 0.0
    return (
        load
        + cfg.teach.mean
        + cfg.measured_holes_per_panel * cfg.measure.mean
        + expected_soft_corrections(cfg) * cfg.path.mean
        + expected_operator_calls(cfg) * cfg.operator_repair.mean
        + cfg.holes_per_panel * cfg.drill.mean
    )


# -- the station ------------------------------------------------------------------
class _Panel:
    """The holes of one panel: readings, limiter outcomes and position errors."""

    __slots__ = ("errors", "hard", "soft")

    def __init__(self, hard: NDArray[np.bool_], soft: NDArray[np.bool_], errors: NDArray[np.float64]) -> None:
        self.hard = hard  # (rows, measured) operator calls, in measuring order
        self.soft = soft  # (rows, measured) path modifications
        self.errors = errors  # (rows, holes) position error, mm


@register_node_kind
class Drilling(EquipmentNode):
    """See the module docstring."""

    kind = "drilling"
    config_type = DrillingConfig
    config: DrillingConfig

    def __init__(self, sim: Simulation, config: DrillingConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue
        p = self.path
        self._rng = {k: sim.stream(f"{p}/holes/{k}") for k in ("trend", "residual", "sensor", "repeatability")}
        self._times: dict[str, tuple[Distribution, np.random.Generator]] = {
            k: (getattr(config, k), sim.stream(f"{p}/{k}")) for k in ("teach", "measure", "path", "drill")
        }
        self._load = config.load.sampler(sim.stream(f"{p}/load")) if config.load is not None else None
        self._idx = measured_indices(config)
        self._P = interpolation_matrix(config)
        self._shape = trend_shape(config.trend_shape, hole_u(config.holes_per_row))
        free = np.ones(config.holes_per_row, dtype=bool)
        free[self._idx] = False
        self._free = free
        self._crew = ctx.crews.get(config.operator_crew)
        self._zero_counts()

    def _zero_counts(self) -> None:
        self.holes_drilled = 0
        self.holes_measured = 0
        self.holes_interpolated = 0
        self.operator_calls = 0
        self.soft_corrections = 0
        self.holes_out_of_tolerance = 0
        self._errors: list[NDArray[np.float64]] = []
        self._interp_errors: list[NDArray[np.float64]] = []

    def _time(self, key: str, n: int) -> NDArray[np.float64]:
        dist, rng = self._times[key]
        return np.asarray(dist.sample_many(rng, n), dtype=float)

    def _draw_panel(self) -> _Panel:
        cfg = self.config
        R, H = cfg.rows, cfg.holes_per_row
        rng = self._rng
        a = rng["trend"].standard_normal((R, 2)) * cfg.trend_mm
        d = a[:, None, :] * self._shape[None, :, None] + rng["residual"].standard_normal((R, H, 2)) * cfg.residual_mm
        m = rng["sensor"].standard_normal((R, H, 2)) * cfg.sensor_mm
        rep = rng["repeatability"].standard_normal((R, H, 2)) * cfg.repeatability_mm
        reading = (d + m)[:, self._idx, :]  # (R, k, 2)
        r = np.hypot(reading[..., 0], reading[..., 1])
        hard = r > cfg.hard_limit_mm
        soft = (r > cfg.soft_limit_mm) & ~hard
        recorded = np.einsum("hk,rka->rha", self._P, reading)
        err = recorded - d + rep
        return _Panel(hard, soft, np.hypot(err[..., 0], err[..., 1]))

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        cfg = self.config
        log = self.sim.recorder.log
        n_holes = cfg.holes_per_panel
        k = len(self._idx)
        while True:
            part = yield from server.acquire(self.queue)
            server.part = part
            if self.controller is not None:
                yield from begin_operation(self, server, part)
            log("start", server.path, part.id, "")
            panel = self._draw_panel()
            # Times of every hole are drawn whether it is measured or not (common random numbers).
            measure = self._time("measure", n_holes).reshape(cfg.rows, -1)[:, self._idx]
            path = self._time("path", n_holes).reshape(cfg.rows, -1)[:, self._idx]
            drill = float(self._time("drill", n_holes).sum())
            pending = float(self._time("teach", 1)[0]) + (self._load() if self._load is not None else 0.0)
            steps = (measure + np.where(panel.soft, path, 0.0)).ravel()
            ok = True
            start = 0
            for stop in np.flatnonzero(panel.hard.ravel()):
                ok = yield from server.work(part, pending + float(steps[start : stop + 1].sum()))
                if not ok:
                    break
                pending, start = 0.0, int(stop) + 1
                yield from self._operator_call(server)
            if ok:
                ok = yield from server.work(part, pending + float(steps[start:].sum()) + drill)
            if self.controller is not None:
                self.controller.completed(self, server, part, ok)
            if not ok:
                server.part = None
                continue
            self._book(part, panel, k)
            self.apply_quality(part)
            assert self.router is not None
            yield from server.deliver(part, self.router(part))
            self.n_out += 1
            server.part = None

    def _operator_call(self, server: Server) -> Generator[simpy.Event, Any, None]:
        """Hard limiter: the robot stops and waits for the operator (a breakdown)."""
        self.operator_calls += 1
        breakdown(server, self.config.operator_repair, mode="operator", policy="resume", crew=self._crew)
        yield from server.wait_ready()

    def _book(self, part: Part, panel: _Panel, k: int) -> None:
        cfg = self.config
        errors = panel.errors
        bad = int((errors > cfg.tolerance_mm).sum())
        part.opportunities += cfg.holes_per_panel
        if bad:
            part.add_defects(bad)
        self.holes_drilled += cfg.holes_per_panel
        self.holes_measured += cfg.rows * k
        self.holes_interpolated += cfg.holes_per_panel - cfg.rows * k
        self.soft_corrections += int(panel.soft.sum())
        self.holes_out_of_tolerance += bad
        self._errors.append(errors.ravel())
        if self._free.any():
            self._interp_errors.append(errors[:, self._free].ravel())

    def hole_errors(self, interpolated_only: bool = False) -> NDArray[np.float64]:
        """Position errors of the holes drilled since the warm-up, mm (one per hole)."""
        chunks = self._interp_errors if interpolated_only else self._errors
        return np.concatenate(chunks) if chunks else np.zeros(0)

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        err = self.hole_errors()
        ierr = self.hole_errors(interpolated_only=True)
        row.update(
            {
                "holes_per_panel": self.config.holes_per_panel,
                "holes_drilled": self.holes_drilled,
                "holes_measured": self.holes_measured,
                "holes_interpolated": self.holes_interpolated,
                "operator_calls": self.operator_calls,
                "soft_limit_corrections": self.soft_corrections,
                "holes_out_of_tolerance": self.holes_out_of_tolerance,
                "hole_error_mean_mm": float(err.mean()) if err.size else math.nan,
                "hole_error_rms_mm": float(np.sqrt((err**2).mean())) if err.size else math.nan,
                "hole_error_p95_mm": float(np.percentile(err, 95)) if err.size else math.nan,
                "hole_error_max_mm": float(err.max()) if err.size else math.nan,
                "interpolated_error_rms_mm": float(np.sqrt((ierr**2).mean())) if ierr.size else math.nan,
            }
        )
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self._zero_counts()
