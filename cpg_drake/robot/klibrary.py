"""The k-library of §III-A: Fourier coefficients of the joint patterns over a
discrete grid of k = (speed, step height), computed once (IK + Fourier) and
stored in ``models/library/<gait>.npz`` (numeric arrays only, loaded without
pickle), so that the controller loads coefficients instead of recomputing
inverse kinematics.

Between grid points the coefficients are interpolated bilinearly. Fourier
coefficients are linear in the pattern, so this blends the two neighbouring
patterns; the paper loads the nearest entry (``interpolate=False``).
"""

from __future__ import annotations

import dataclasses
import typing
import json
from pathlib import Path

import numpy as np

from cpg_drake.cpg.fourier import DEFAULT_NUM_HARMONICS
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.io import ReadNpz, WriteNpzAtomic
from cpg_drake.robot.body_plan import BodyPlanPath, LoadBodyPlan
from cpg_drake.robot.kinematics import DEFAULT_LEG_GEOMETRY, LegGeometry
from cpg_drake.robot.leg_motion import (BodyMotionSeries, LegMotionDesign,
                                        PatternCoefficients, SeriesValues)
from cpg_drake.resources import LoadPreset, ModelsDir

@dataclasses.dataclass(frozen=True)
class GaitMotion:
    """Our leg-motion design per gait (not part of Table I).

    Attributes:
        period: Stride period T (s).
        duty_factor: Fraction of T each foot is on the ground.
        max_speed: Top of the speed grid (m/s); the stroke v β T must stay
            within the leg's reach, and the grid must leave room above the
            range for the supervisor's speed boost.
        speed_range: The speeds the gait is designed and measured for
            (m/s, docs/gaits.md); the grid from 0 (stepping in place, where
            every run starts) to ``max_speed`` is wider.
        design: The foot paths (hip height, body motion, loads).
        common_clock: The contact-driven phase moves the gait's common
            clock, not each leg's: in the flight gaits the touchdowns are
            set by the flight, and one pair waiting for the ground (or
            hurrying) alone breaks the body's rocking (measured, bound at
            0.5 m/s: 0.58 of the commanded distance per leg, 1.11 common).
        controller: The controller the gait is designed to run with, as
            scenario fields (``reflexes``, ``heading``, ``speed_control``):
            they are the defaults of a scenario in this gait
            (``LoadScenario``), under whatever the scenario itself sets.
            None: the default controller (the walk and the trot).
        learned_plan: The feet are planned under the body's height and
            pitch learned on the robot (``cpg_drake.robot.body_plan``,
            models/library/<gait>_body_plan.json, from
            scripts/learn_body_plan.py) instead of the design's prediction.
    """

    period: float
    duty_factor: float
    max_speed: float
    speed_range: tuple = (0.2, 1.2)
    design: LegMotionDesign = LegMotionDesign()
    common_clock: bool = False
    controller: typing.Optional[dict] = None
    learned_plan: bool = False

    def GaitData(self) -> dict:
        """What a k-library keeps of this beyond its patterns."""
        return {"speed_range": [float(v) for v in self.speed_range],
                "common_clock": bool(self.common_clock)}


# The dynamic gaits' designs: the legs push with half-sine loads and the
# body moves as those loads make it (height, pitch, roll, flights), with
# the servos' and sliders' deflection under the load in the patterns
# (leg_motion.py). Short periods keep the bound's and the jump's rocking
# small (it grows as T²: ±12° planned at T = 0.35 s, ±15° at 0.4 s). The
# pronk's plan also carries the legs' own momentum: its four legs swing
# forward together in the flight, which pitches the body nose-down, and a
# plan without it lands front feet first and loses a third of the stride
# to the rocking that follows (measured at 0.8 m/s: 0.79 of the commanded
# distance without, 1.06 with; peak foot force 3.2 kN, 1.6 kN). The bound
# and the jump rock less than their plan already; adding the legs'
# momentum to it (±16° for the bound) makes the bound fall and the jump
# overshoot its speed by a third.
_DYNAMIC = LegMotionDesign(body_dynamics=True, attitude_dynamics=True,
                           load_compensation=True)
_PRONK = dataclasses.replace(_DYNAMIC, leg_momentum=True)

# The controller of models/presets/next.yaml (the modules beyond the
# paper's reflexes: stance posture toward the designed body motion,
# contact-driven phase, foot placement, stumble correction, yaw strokes; no
# RPY or body balance module, which fight the designed rocking). Measured
# with ``cpg-drake run --scenario-text "{cpg: {gait: G}, speed_mps: 0.5}"``
# for 8 s, the share of the commanded distance with the default controller
# / with this one: pace 0.34 / 0.90, bound fell at 1.7 s / 1.04, jump 1.11
# / 0.99, pronk 1.42 / 1.08 (docs/gaits.md).
_BEYOND_PAPER = LoadPreset("next")
# The pace at the top of its range needs the higher swing (10 s at
# 1.2 m/s: fell at 7.5 s with 0.08 m, 0.94 of the commanded distance with
# 0.10 m; at 0.2, 0.5 and 0.7 m/s 0.94, 0.95, 0.96 with 0.10 m).
# The pace does not pitch by design, so it keeps the default controller's
# push responses, which next.yaml holds back for the flight gaits (2000 N
# side pushes at 0.7 m/s, tuning split: 6/6 with them, 1/6 without).
# A slow pace crabs sideways faster than the heading loop's yaw can take
# back (v sin ψ), so it holds its line with sideways steps too (20 s at
# 0.22 / 0.3 / 0.4 m/s, drift per 10 m: 1.30 / 1.00 / - without, 0.48 /
# 0.34 / 0.26 with; a 7 cm cap rolls the body 14°, 10 cm 17-19°), and
# its heading loop asks more heading per m off the line below 0.6 m/s
# (0.33 / 0.27 / 0.20 with both).
_PACE = {**_BEYOND_PAPER,
         "cpg": {**_BEYOND_PAPER.get("cpg", {}), "step_height_m": 0.10},
         "heading": {**_BEYOND_PAPER["heading"], "line_speed_ref_mps": 0.6},
         "reflexes": {**_BEYOND_PAPER["reflexes"],
                      "foot_placement": {"enabled": True, "line_gain": 1.0,
                                         "max_line_step_m": 0.05,
                                         "line_fade_speed_mps": 0.6},
                      "contact_phase": {"enabled": True}}}

# The bound's pairs catch a side push one after the other, a body length
# apart, and the first catch alone turns the body (hind feet 350-430 N
# sideways, 107°/s of yaw): each foot steps for its own hip's sideways
# velocity, so the pair the yaw carries out steps further (push:sides
# tuning split, 12 runs: 11/12 with it, 9/12 without; docs/gaits.md).
_BOUND = {**_BEYOND_PAPER,
          "reflexes": {**_BEYOND_PAPER["reflexes"],
                       "foot_placement": {
                           **_BEYOND_PAPER["reflexes"]["foot_placement"],
                           "hip_velocity": True}}}

# The pronk's legs move together, so it does not rock by design and keeps
# the RPY balance module (Eq. 6) that next.yaml holds off for the rocking
# gaits. A side push lands it on one pair; with the module that pair's
# stance rolls the body half as fast and it lifts off at -13° instead of
# -33° (push:sides, 2000 N at 0.55 m/s, tuning split: 5/12 with it, 0/12
# without), at a net cost of transport 8-32% higher (docs/gaits.md).
_PRONK_CONTROLLER = {**_BEYOND_PAPER,
                     "reflexes": {**_BEYOND_PAPER["reflexes"],
                                  "rpy": {"enabled": True}}}

# A short trot period keeps the open-loop trot from toppling about its
# support diagonal; four-foot overlap (β = 0.6) damps the slow roll mode at
# low speed and, measured over 10 rock-bar seeds, turns 5/10 crossings into
# 9/10 (β = 0.65 is worse again). The walk needs its three-foot support.
# The bound's feet are planned under the height and pitch learned on the
# robot (cpg_drake/robot/body_plan.py): under the design's predicted
# ±11.7° the body reached one extreme only, and the pair swinging under
# the other scraped and landed in mid-swing, in one of two mirror-image
# motions the moment of a gait change picked; into the bound 19 of 25
# transitions pass with the plan, 5 of 25 without (docs/gaits.md).
GAIT_MOTIONS = {
    "walk": GaitMotion(period=0.8, duty_factor=0.75, max_speed=0.7,
                       speed_range=(0.2, 0.6)),
    "trot": GaitMotion(period=0.5, duty_factor=0.6, max_speed=1.5,
                       speed_range=(0.2, 1.2)),
    "pace": GaitMotion(period=0.5, duty_factor=0.6, max_speed=1.5,
                       speed_range=(0.2, 1.2), controller=_PACE),
    "jump": GaitMotion(period=0.35, duty_factor=0.4, max_speed=1.2,
                       speed_range=(0.3, 0.8), design=_DYNAMIC,
                       common_clock=True, controller=_BEYOND_PAPER),
    "bound": GaitMotion(period=0.35, duty_factor=0.4, max_speed=1.2,
                        speed_range=(0.3, 0.8), design=_DYNAMIC,
                        common_clock=True, controller=_BOUND,
                        learned_plan=True),
    "pronk": GaitMotion(period=0.4, duty_factor=0.6, max_speed=1.2,
                        speed_range=(0.3, 0.8), design=_PRONK,
                        common_clock=True, controller=_PRONK_CONTROLLER),
}
SPEED_STEP = 0.1
DEFAULT_STEP_HEIGHTS = (0.04, 0.06, 0.08, 0.10, 0.12, 0.14, 0.16)


def DefaultSpeeds(gait: str) -> tuple:
    """0, 0.1, ... up to the gait's max_speed (m/s)."""
    top = GAIT_MOTIONS[GetGait(gait).name].max_speed
    return tuple(np.round(np.arange(0.0, top + 1e-9, SPEED_STEP), 3))


@dataclasses.dataclass(frozen=True)
class KLibrary:
    """Coefficients a, b of shape (speeds, heights, 4 joints, 4 legs, N+1),
    the leg-motion design they were made with, and the body motion that
    design plans (``body_motion``: per speed and step height, the Fourier
    series over the gait phase of the body's height, pitch, roll and
    fore-aft offset about its steady motion,
    ``cpg_drake.robot.leg_motion.BodyMotionSeries``; zero for the walking
    gaits, which hold the body still)."""

    gait: str
    period: float
    duty_factor: float
    speeds: np.ndarray
    step_heights: np.ndarray
    a: np.ndarray
    b: np.ndarray
    design: dict
    body_motion: np.ndarray | None = None
    gait_data: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        shape = (len(self.speeds), len(self.step_heights), 4, 4)
        if self.a.shape[:4] != shape or self.b.shape != self.a.shape:
            raise ValueError(f"KLibrary {self.gait}: coefficient arrays of "
                             f"shape {self.a.shape} do not match the grid "
                             f"{shape}")
        for name in ("speeds", "step_heights"):
            grid = np.asarray(getattr(self, name))
            if grid.size < 1 or np.any(np.diff(grid) <= 0):
                raise ValueError(f"KLibrary {self.gait}: {name} must be "
                                 f"increasing")
        if not (np.all(np.isfinite(self.a)) and np.all(np.isfinite(self.b))):
            raise ValueError(f"KLibrary {self.gait}: non-finite coefficients")
        if self.body_motion is None:
            object.__setattr__(self, "body_motion", np.zeros(
                shape[:2] + (4, 1), dtype=complex))
        motion = np.asarray(self.body_motion)
        if motion.ndim != 4 or motion.shape[:3] != shape[:2] + (4,) \
                or not np.all(np.isfinite(motion)):
            raise ValueError(f"KLibrary {self.gait}: body_motion of shape "
                             f"{motion.shape} does not match the grid "
                             f"{shape[:2]}")

    @property
    def operating_speeds(self) -> tuple[float, float]:
        """The speeds the gait is designed for (``GaitMotion.speed_range``;
        the grid's range for a library without it)."""
        lo, hi = self.gait_data.get("speed_range", self.speed_range)
        return float(lo), float(hi)

    @property
    def common_clock(self) -> bool:
        """``GaitMotion.common_clock`` of the gait."""
        return bool(self.gait_data.get("common_clock", False))

    @property
    def hip_height_m(self) -> float:
        """The mean hip height the design holds the body at."""
        return float(self.design.get("hip_height_m",
                                     LegMotionDesign().hip_height_m))

    def BodyMotion(self, speed: float, step_height: float, tau,
                   rates: bool = False):
        """The designed body height offset (m), pitch, roll (rad) and
        fore-aft offset (m) at the gait phases τ for the stride ``speed``
        and ``step_height`` (both clipped to the grid), shape (4,) +
        τ.shape; with ``rates`` also their time derivatives."""
        def Weights(grid, value, name):
            i, w = _Bracket(grid, float(np.clip(value, grid[0], grid[-1])),
                            name, self.gait)
            return ((i, 1.0 - w), (min(i + 1, len(grid) - 1), w))
        Z = sum(ws * wh * self.body_motion[i, j]
                for i, ws in Weights(self.speeds, speed, "speed_mps")
                for j, wh in Weights(self.step_heights, step_height,
                                     "step_height_m"))
        return SeriesValues(Z, tau, self.period if rates else None)

    @property
    def speed_range(self) -> tuple[float, float]:
        return float(self.speeds[0]), float(self.speeds[-1])

    @property
    def step_height_range(self) -> tuple[float, float]:
        return float(self.step_heights[0]), float(self.step_heights[-1])

    def Coefficients(self, speed: float, step_height: float,
                     interpolate: bool = True):
        """(a, b), each (4 joint types, 4 legs, N+1), at k = (v, h)."""
        si, sw = _Bracket(self.speeds, speed, "speed_mps", self.gait)
        hi, hw = _Bracket(self.step_heights, step_height, "step_height_m",
                          self.gait)
        if not interpolate:
            si, sw = (si + 1, 0.0) if sw > 0.5 else (si, 0.0)
            hi, hw = (hi + 1, 0.0) if hw > 0.5 else (hi, 0.0)

        def Blend(c):
            s0 = (1 - hw) * c[si, hi] + hw * c[si, min(hi + 1, c.shape[1] - 1)]
            s1i = min(si + 1, c.shape[0] - 1)
            s1 = (1 - hw) * c[s1i, hi] + hw * c[s1i, min(hi + 1,
                                                         c.shape[1] - 1)]
            return (1 - sw) * s0 + sw * s1

        return Blend(self.a), Blend(self.b)

    def Save(self, path) -> None:
        """Writes the library as npz (numeric arrays only), atomically."""
        WriteNpzAtomic(path, a=self.a, b=self.b, speeds=self.speeds,
                       step_heights=self.step_heights,
                       period=np.array(self.period),
                       duty_factor=np.array(self.duty_factor),
                       gait=np.array(self.gait),
                       design_json=np.array(json.dumps(self.design)),
                       body_motion_re=np.real(self.body_motion),
                       body_motion_im=np.imag(self.body_motion),
                       gait_json=np.array(json.dumps(self.gait_data)))

    @classmethod
    def Load(cls, path) -> "KLibrary":
        data = ReadNpz(path, what="k-library file",
                       required=("a", "b", "speeds", "step_heights",
                                 "period", "duty_factor", "gait"))
        motion = None
        if "body_motion_re" in data and "body_motion_im" in data:
            motion = data["body_motion_re"] + 1j * data["body_motion_im"]
        try:
            return cls(gait=str(data["gait"]), period=float(data["period"]),
                       duty_factor=float(data["duty_factor"]),
                       speeds=data["speeds"],
                       step_heights=data["step_heights"],
                       a=data["a"], b=data["b"],
                       design=json.loads(str(data.get("design_json", "{}"))),
                       body_motion=motion,
                       gait_data=json.loads(str(data.get("gait_json", "{}"))))
        except (TypeError, ValueError) as e:
            raise ValueError(f"k-library file {path} is corrupt: {e}") \
                from None


def _Bracket(grid, value, name, gait):
    lo, hi = float(grid[0]), float(grid[-1])
    if not np.isfinite(value) or value < lo - 1e-9 or value > hi + 1e-9:
        raise ValueError(f"{name} = {value} is outside the {gait} k-library "
                         f"range [{lo:g}, {hi:g}]")
    if len(grid) == 1:
        return 0, 0.0
    i = int(np.clip(np.searchsorted(grid, value, side="right") - 1, 0,
                    len(grid) - 2))
    w = (value - grid[i]) / (grid[i + 1] - grid[i])
    return i, float(np.clip(w, 0.0, 1.0))


def LibraryPath(gait: str) -> Path:
    """models/library/<gait>.npz."""
    return ModelsDir() / "library" / f"{GetGait(gait).name}.npz"


def BuildKLibrary(gait: str, period: float | None = None,
                  speeds=None, step_heights=DEFAULT_STEP_HEIGHTS,
                  design: LegMotionDesign | None = None,
                  geometry: LegGeometry | None = None,
                  num_harmonics: int = DEFAULT_NUM_HARMONICS,
                  duty_factor: float | None = None,
                  body_plan: np.ndarray | None = None) -> KLibrary:
    """Runs the leg-motion design, IK and Fourier over the k grid.

    ``body_plan`` (2, K+1): the body height and pitch the feet are planned
    under (``BodyMotionSeries``); None: the gait's learned plan if it has
    one (``GaitMotion.learned_plan``), else the design's prediction."""
    g = GetGait(gait)
    motion = GAIT_MOTIONS[g.name]
    if body_plan is None and motion.learned_plan:
        path = BodyPlanPath(g.name)
        if not path.exists():
            raise ValueError(f"the {g.name}'s feet are planned under a "
                             f"learned body plan, and {path} is missing: "
                             f"learn it with python scripts/"
                             f"learn_body_plan.py --gait {g.name}")
        body_plan = LoadBodyPlan(path)
    period = motion.period if period is None else period
    duty = motion.duty_factor if duty_factor is None else duty_factor
    design = design or motion.design
    geometry = geometry or DEFAULT_LEG_GEOMETRY
    speeds = np.asarray(DefaultSpeeds(g.name) if speeds is None else speeds,
                        dtype=float)
    heights = np.asarray(step_heights, dtype=float)
    shape = (speeds.size, heights.size, 4, 4, num_harmonics + 1)
    a = np.empty(shape)
    b = np.empty(shape)
    for i, v in enumerate(speeds):
        for j, h in enumerate(heights):
            a[i, j], b[i, j] = PatternCoefficients(
                v, h, period, duty, design, geometry, num_harmonics,
                phase_offsets=g.phase_offsets, body_plan=body_plan)
    motion_series = np.stack([np.stack([
        BodyMotionSeries(v, period, duty, g.phase_offsets, design, geometry,
                         h, body_plan=body_plan) for h in heights])
        for v in speeds])
    return KLibrary(gait=g.name, period=period, duty_factor=duty,
                    speeds=speeds, step_heights=heights, a=a, b=b,
                    design=json.loads(json.dumps(dataclasses.asdict(design))),
                    body_motion=motion_series, gait_data=motion.GaitData())


_LOADED: dict = {}


def LoadKLibrary(gait: str) -> KLibrary:
    """The shipped library for ``gait``, read once per file version (every
    scenario validation and diagram build asks for it; a KLibrary is never
    modified, so it can be shared)."""
    path = LibraryPath(gait)
    try:
        stamp = path.stat().st_mtime_ns
    except FileNotFoundError:
        return KLibrary.Load(path)          # raises, naming the file
    key = (str(path), stamp)
    if key not in _LOADED:
        _LOADED[key] = KLibrary.Load(path)
    return _LOADED[key]
