"""The gaits' measured body speed per stride speed (beyond the paper).

The k-library's pattern at stride speed s sweeps the stance feet back at s,
but the body does not run at s: the foot-offset modules and the
contact-driven phase lengthen the stroke and shorten the swing, and a
flight adds ground (measured at a 0.5 m/s stride with next.yaml's
controller: the walk, trot, jump, bound and pronk run 0.56-0.58 m/s, the
pace 0.45). A gait command then hands the new gait a stride that runs
12-16% fast, with only 0.05 m/s below the top of a ±25% band.

``scripts/calibrate_speeds.py`` measures v(s) per gait on flat ground with
the speed loop off and writes ``models/library/speed_calibration.json``;
with ``cpg.speed_calibration`` the ``CpgCommander`` strides at s(v), the
inverse, so that the commanded speed is the body's (the supervisor's speed
loop then only corrects what the terrain adds). Between the measured
points s(v) is linear; below the slowest and above the fastest it keeps
the end points' ratio s / v.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.io import ReadJson, WriteJsonAtomic
from cpg_drake.resources import ModelsDir


def CalibrationPath() -> Path:
    """models/library/speed_calibration.json."""
    return ModelsDir() / "library" / "speed_calibration.json"


@dataclasses.dataclass(frozen=True)
class SpeedCalibration:
    """One gait's measured body speeds ``speed_mps`` at the stride speeds
    ``stride_mps`` (both increasing, m/s)."""

    gait: str
    stride_mps: tuple
    speed_mps: tuple

    def __post_init__(self):
        s = np.asarray(self.stride_mps, dtype=float)
        v = np.asarray(self.speed_mps, dtype=float)
        where = f"speed calibration of the {self.gait}"
        if s.ndim != 1 or s.size < 1 or s.shape != v.shape:
            raise ValueError(f"{where}: stride_mps and speed_mps must be "
                             f"lists of the same length (got {s.size} and "
                             f"{v.size})")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
            raise ValueError(f"{where}: non-finite speeds")
        if np.any(s <= 0) or np.any(v <= 0):
            raise ValueError(f"{where}: the speeds must be positive (a "
                             f"stride that does not move the body forward "
                             f"cannot be inverted)")
        if np.any(np.diff(s) <= 0) or np.any(np.diff(v) <= 0):
            raise ValueError(f"{where}: the measured speed must rise with "
                             f"the stride speed (stride {s.tolist()}, speed "
                             f"{v.tolist()})")

    def Stride(self, speed: float) -> float:
        """s(v): the stride speed that makes the body speed ``speed``."""
        s = np.asarray(self.stride_mps, dtype=float)
        v = np.asarray(self.speed_mps, dtype=float)
        speed = float(speed)
        if speed <= v[0]:
            return speed * s[0] / v[0]
        if speed >= v[-1]:
            return speed * s[-1] / v[-1]
        return float(np.interp(speed, v, s))

    def ToDict(self) -> dict:
        """The table as the calibration file stores it."""
        return {"stride_mps": [float(x) for x in self.stride_mps],
                "speed_mps": [float(x) for x in self.speed_mps]}


def LoadSpeedCalibrations(path=None) -> dict:
    """gait name -> SpeedCalibration, from ``path`` (default
    ``CalibrationPath()``); raises naming the file and the bad entry."""
    path = Path(path) if path is not None else CalibrationPath()
    data = ReadJson(path, "speed calibration")
    gaits = data.get("gaits") if isinstance(data, dict) else None
    if not isinstance(gaits, dict):
        raise ValueError(f"{path}: no 'gaits' mapping (write it with "
                         f"scripts/calibrate_speeds.py)")
    out = {}
    for name, entry in gaits.items():
        gait = GetGait(name).name
        try:
            out[gait] = SpeedCalibration(gait, tuple(entry["stride_mps"]),
                                         tuple(entry["speed_mps"]))
        except (KeyError, TypeError) as e:
            raise ValueError(f"{path}: gait {name!r} needs stride_mps and "
                             f"speed_mps lists ({e})") from None
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
    return out


def WriteSpeedCalibrations(path, calibrations: dict, **about) -> None:
    """Writes ``calibrations`` (gait -> SpeedCalibration) and ``about``
    (how they were measured) to ``path``."""
    WriteJsonAtomic(path, {**about, "gaits": {
        g: c.ToDict() for g, c in calibrations.items()}})


def FitCalibration(gait: str, strides, speeds) -> SpeedCalibration:
    """A SpeedCalibration from measured (stride, body speed) points: sorted
    by stride, and where the body speed does not rise with the stride the
    points are pooled into their mean (a monotone fit, so it inverts)."""
    points = sorted(zip((float(s) for s in strides),
                        (float(v) for v in speeds)))
    blocks = []          # [sum stride, sum speed, count]
    for s, v in points:
        blocks.append([s, v, 1])
        while len(blocks) > 1 and \
                blocks[-1][1] / blocks[-1][2] <= blocks[-2][1] / blocks[-2][2]:
            s2, v2, n2 = blocks.pop()
            blocks[-1][0] += s2
            blocks[-1][1] += v2
            blocks[-1][2] += n2
    return SpeedCalibration(gait, tuple(b[0] / b[2] for b in blocks),
                            tuple(b[1] / b[2] for b in blocks))
