"""A body plan learned on the robot (beyond the paper): the height and
pitch over the gait phase that a dynamic gait's feet are planned under.

The dynamic gaits' designs (``leg_motion.BodyMotionSeries``) predict the
body's motion from the legs' designed loads on a rigid body, and write
every foot path relative to that predicted body. For the bound the
prediction is far from what the robot does: it plans ±11.7° of pitch, the
body reaches one extreme and not the other, and the pair swinging under
the extreme it misses scrapes and lands in mid-swing (docs/gaits.md). A
learned plan replaces the predicted height and pitch by the ones measured
on the robot running the gait, iterated to a fixed point

    P_{n+1} = P_n + α (R(P_n) - P_n),

with R(P) the realized motion (over the gait phase, from a run's logs) of
the gait built on the plan P (``scripts/learn_body_plan.py``). At the fixed
point the feet are planned under the body the robot has.

A plan is stored as JSON (``models/library/<gait>_body_plan.json``): the
one-sided Fourier coefficients Z_k (Re Σ Z_k e^{2πikτ}) of the height
about its mean (m) and of the pitch (rad, + nose down, with its mean), k =
0..``harmonics``, and how it was learned.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.cpg.phase_coupling import GaitPhase
from cpg_drake.io import ReadJson, WriteTextAtomic
from cpg_drake.resources import ModelsDir
from cpg_drake.robot.leg_motion import BODY_HARMONICS

PLAN_HARMONICS = 6
_ROWS = ("height_m", "pitch_rad")


def FitBodySeries(tau, values, harmonics: int = PLAN_HARMONICS,
                  mean: bool = True) -> np.ndarray:
    """Least-squares one-sided Fourier coefficients (BODY_HARMONICS + 1,
    complex; zero above ``harmonics``) of ``values`` sampled at the phases
    ``tau`` (cycles), so that ``SeriesValues`` gives them back; ``mean``
    False drops the mean (k = 0)."""
    tau = np.asarray(tau, dtype=float).reshape(-1)
    values = np.asarray(values, dtype=float).reshape(-1)
    if tau.size != values.size or tau.size < 2 * harmonics + 1:
        raise ValueError(f"need at least {2 * harmonics + 1} samples of "
                         f"matching phase and value, got {tau.size} and "
                         f"{values.size}")
    columns = [np.ones_like(tau)]
    for k in range(1, harmonics + 1):
        columns += [np.cos(2 * np.pi * k * tau), -np.sin(2 * np.pi * k * tau)]
    c, *_ = np.linalg.lstsq(np.stack(columns, axis=1), values, rcond=None)
    Z = np.zeros(BODY_HARMONICS + 1, dtype=complex)
    Z[0] = c[0] if mean else 0.0
    Z[1:harmonics + 1] = c[1::2] + 1j * c[2::2]
    return Z


def RealizedBodyPlan(logs: dict, gait: str, t_start: float, t_end: float,
                     harmonics: int = PLAN_HARMONICS) -> np.ndarray:
    """The body's height (about its mean) and pitch over the gait phase in
    a run's logs (``body_pose_rpy``, ``leg_phase``, ``t``) between
    ``t_start`` and ``t_end``, as a plan (2, BODY_HARMONICS + 1)."""
    t = np.asarray(logs["t"], dtype=float)
    window = (t >= t_start) & (t <= t_end)
    if window.sum() < 2 * harmonics + 1:
        raise ValueError(f"the logs hold {int(window.sum())} samples in "
                         f"[{t_start}, {t_end}] s; a plan of {harmonics} "
                         f"harmonics needs at least {2 * harmonics + 1}")
    offsets = GetGait(gait).phase_offsets
    phases = np.asarray(logs["leg_phase"], dtype=float)[:, window] % 1.0
    tau = np.array([GaitPhase(p, offsets) for p in phases.T])
    pose = np.asarray(logs["body_pose_rpy"], dtype=float)[:, window]
    return np.stack([FitBodySeries(tau, pose[2], harmonics, mean=False),
                     FitBodySeries(tau, pose[4], harmonics)])


def BodyPlanPath(gait: str) -> Path:
    """models/library/<gait>_body_plan.json."""
    return ModelsDir() / "library" / f"{GetGait(gait).name}_body_plan.json"


def SaveBodyPlan(path, gait: str, plan, learned: dict,
                 harmonics: int = PLAN_HARMONICS) -> None:
    """Writes ``plan`` (2, BODY_HARMONICS + 1) up to ``harmonics`` and
    ``learned`` (how it was learned) as JSON."""
    plan = np.asarray(plan)
    if np.any(np.abs(plan[:, harmonics + 1:]) > 0):
        raise ValueError(f"the plan has harmonics above {harmonics}")
    data = {"gait": GetGait(gait).name, "harmonics": int(harmonics),
            **{row: [[float(z.real), float(z.imag)]
                     for z in plan[i, :harmonics + 1]]
               for i, row in enumerate(_ROWS)},
            "learned": learned}
    # One line per coefficient, so a new plan reads as a short diff.
    text = json.dumps(data, indent=1)
    text = re.sub(r"\[\s+(-?[\d.e+-]+),\s+(-?[\d.e+-]+)\s+\]", r"[\1, \2]",
                  text)
    WriteTextAtomic(path, text + "\n")


def LoadBodyPlan(path) -> np.ndarray:
    """The plan (2, BODY_HARMONICS + 1) stored at ``path``."""
    data = ReadJson(path, "body plan")
    plan = np.zeros((2, BODY_HARMONICS + 1), dtype=complex)
    for i, row in enumerate(_ROWS):
        try:
            values = np.asarray(data.get(row, []), dtype=float)
        except (TypeError, ValueError):
            values = np.zeros((0, 0))
        if values.ndim != 2 or values.shape[1] != 2 or not (
                1 <= len(values) <= BODY_HARMONICS + 1) or not np.all(
                    np.isfinite(values)):
            raise ValueError(f"body plan {path}: {row!r} must be a list of "
                             f"finite [re, im] pairs, k = 0..harmonics")
        plan[i, :len(values)] = values[:, 0] + 1j * values[:, 1]
    return plan
