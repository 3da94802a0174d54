"""A CPG unit's parameters (``CpgParams``) and their run-time form, the
*targets vector* that the unit's compiled kernel reads.

Three quantities of a unit change at run time (§II-A, requirement 2: a new
speed, stride or gait without rebuilding anything): the Fourier
coefficients (Eq. 2), the leg phase offsets (Table I) and the network
dynamics (W, α, τ at the running period, and ω). Each is held as a C¹ blend
from the value and rate it had when it was last retargeted to its new end
value, so the joint commands stay C¹ however often the targets change.
All of it is one flat float vector (layout in ``cpg_drake.cpg.kernel``):
it lives in a Drake context (a discrete state of the system that commands
the unit, e.g. ``cpg_drake.control.cpg_commander.CpgCommander``) and
reaches the unit through its ``targets`` input port.

``Retarget`` is the one place where a blend is restarted; the blend itself
(a cubic Hermite) is evaluated by the kernel's ``BlendAt``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cpg_drake.cpg import kernel
from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.network import RecurrentNetwork
from cpg_drake.cpg.phase_coupling import WrapCycles


@dataclasses.dataclass(frozen=True)
class CpgParams:
    """Parameters of one CPG unit.

    Attributes:
        network: The Eq. 3 network (W, τ, α at its design period).
        a, b: Fourier coefficients per leg, shape (4, N+1); a[:, 0] is the
            offset (mean) of each leg's pattern, b[:, 0] is ignored.
        period: T (s). τ is scaled by network.period / T.
        phase_offsets: Leg offsets as fractions of T; default: the
            network's gait.
        regulation_gain: c of Eq. 5.
        reflex_gain_floor: Smallest |κ_i| (rad), see ``cpg_drake.cpg.unit``.
    """

    network: RecurrentNetwork
    a: np.ndarray
    b: np.ndarray
    period: float
    phase_offsets: tuple | None = None
    regulation_gain: float = 2.0
    reflex_gain_floor: float = 0.2

    def __post_init__(self):
        a = np.array(self.a, dtype=float)
        b = np.array(self.b, dtype=float)
        if a.ndim == 1:
            a = np.tile(a, (NUM_LEGS, 1))
        if b.ndim == 1:
            b = np.tile(b, (NUM_LEGS, 1))
        if a.shape != b.shape or a.ndim != 2 or a.shape[0] != NUM_LEGS \
                or a.shape[1] < 2:
            raise ValueError(
                f"CpgParams: a and b must have shape (4, N+1) with N >= 1, "
                f"got {a.shape} and {b.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError("CpgParams: Fourier coefficients must be finite")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ValueError(f"CpgParams: period must be positive, got "
                             f"{self.period!r}")
        offsets = (self.network.phase_offsets if self.phase_offsets is None
                   else self.phase_offsets)
        offsets = tuple(float(o) for o in offsets)
        if len(offsets) != NUM_LEGS or not np.all(np.isfinite(offsets)):
            raise ValueError(f"CpgParams: phase_offsets must be 4 finite "
                             f"fractions, got {offsets!r}")
        if not (np.isfinite(self.regulation_gain) and
                self.regulation_gain >= 0):
            raise ValueError(f"CpgParams: regulation_gain must be >= 0, got "
                             f"{self.regulation_gain!r}")
        if not (np.isfinite(self.reflex_gain_floor) and
                self.reflex_gain_floor > 0):
            raise ValueError(f"CpgParams: reflex_gain_floor must be > 0, got "
                             f"{self.reflex_gain_floor!r}")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "period", float(self.period))
        object.__setattr__(self, "phase_offsets", offsets)

    @property
    def num_harmonics(self) -> int:
        return self.a.shape[1] - 1

    @property
    def signs(self) -> np.ndarray:
        """s_i of κ_i: the sign of each leg's a_1 (fixed when a unit is
        built, so that κ stays continuous through run-time changes)."""
        return NeuronSigns(self.a[:, 1])

    @classmethod
    def FromSeries(cls, network: RecurrentNetwork,
                   series: list[FourierSeries], **kwargs) -> "CpgParams":
        """Builds the parameters from one FourierSeries per leg."""
        if len(series) != NUM_LEGS:
            raise ValueError("need one FourierSeries per leg")
        periods = {s.period for s in series}
        if len(periods) != 1:
            raise ValueError(f"legs' patterns have different periods "
                             f"{sorted(periods)}")
        return cls(network=network, a=np.stack([s.a for s in series]),
                   b=np.stack([s.b for s in series]),
                   period=periods.pop(), **kwargs)


def NeuronSigns(a1) -> np.ndarray:
    """The sign of each a_1 (+1 for zero)."""
    return np.where(np.asarray(a1) < 0.0, -1.0, 1.0)


def NeuronGains(a1, floor, signs=None) -> np.ndarray:
    """κ_i = s_i max(|a_1i|, floor), with s_i the sign of a_1 (or given)."""
    a1 = np.asarray(a1, dtype=float)
    if signs is None:
        signs = NeuronSigns(a1)
    return signs * np.maximum(np.abs(a1), floor)


def StackedCoefficients(a, b) -> np.ndarray:
    """The coefficient block of the targets: a then b, (2, 4, N+1)."""
    return np.stack([np.asarray(a, dtype=float), np.asarray(b, dtype=float)])


def PackNetwork(network: RecurrentNetwork, period: float) -> np.ndarray:
    """The network block of the targets: W, α, τ scaled to the period, ω."""
    return np.concatenate([network.W.ravel(), network.alpha,
                           network.Rates(period), [2.0 * np.pi / period]])


def MakeTargets(params: CpgParams, signs=None) -> np.ndarray:
    """The targets vector of ``params``, every quantity at rest at its value
    (``signs`` default: ``params.signs``)."""
    signs = params.signs if signs is None else np.asarray(signs, float)
    coef = StackedCoefficients(params.a, params.b)
    offsets = np.asarray(params.phase_offsets, dtype=float)
    network = PackNetwork(params.network, params.period)
    return kernel.PackTargets(
        params.num_harmonics, params.regulation_gain,
        params.reflex_gain_floor, signs,
        (0.0, 0.0, coef, coef, None), (0.0, 0.0, offsets, offsets, None),
        (0.0, 0.0, network, network, None))


def SameValues(a, b, atol: float = 1e-12) -> bool:
    """np.allclose(a, b, rtol=0, atol=atol) for same-shape arrays, in a
    few microseconds instead of ~50."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and float(np.max(np.abs(a - b))) <= atol


def Retarget(targets: np.ndarray, t: float, duration: float,
             coefficients=None, phase_offsets=None,
             network: np.ndarray | None = None) -> np.ndarray:
    """A new targets vector whose changed quantities blend, from time t over
    ``duration``, from their value and rate at t to the new ends.

    Args:
        targets: The current targets vector.
        coefficients: New (2, 4, N+1) coefficients (``StackedCoefficients``)
            or None to keep them.
        phase_offsets: New leg offsets (fractions of T), reached the
            shortest way round the cycle from the running ones, or None.
        network: New network block (``PackNetwork``) or None.

    A quantity whose new end equals its current end keeps the blend it has
    (so a retarget to what is already the target changes nothing).
    """
    if not (np.isfinite(duration) and duration >= 0):
        raise ValueError(f"transition duration must be >= 0 s, got "
                         f"{duration!r}")
    layout = kernel.TargetsLayout(targets)
    blocks = []
    for block, new in ((layout.coefficients, coefficients),
                       (layout.offsets, phase_offsets),
                       (layout.network, network)):
        end = kernel.BlendEnd(targets, block)
        if new is not None:
            new = np.ravel(np.asarray(new, dtype=float))
            if new.size != block.size:
                raise ValueError(f"retarget: {block.name} needs {block.size} "
                                 f"numbers, got {new.size}")
            if block is layout.offsets and not SameValues(new, end):
                current, _, _ = kernel.BlendAt(targets, block, t)
                new = current + WrapCycles(new - current)
        if new is None or SameValues(new, end):
            blocks.append(kernel.BlendFields(targets, block))
            continue
        value, rate, moving = kernel.BlendAt(targets, block, t)
        blocks.append((float(t), float(duration), value, new,
                       rate if moving else None))
    header = kernel.TargetsHeader(targets)
    return kernel.PackTargets(*header, *blocks)


def OffsetsAt(targets: np.ndarray, t: float) -> np.ndarray:
    """The leg offsets (fractions of T) a targets vector holds at time t."""
    layout = kernel.TargetsLayout(targets)
    value, _, _ = kernel.BlendAt(targets, layout.offsets, t)
    return value


def WithSigns(targets: np.ndarray, signs) -> np.ndarray:
    """``targets`` with the neuron gains' signs s_i replaced."""
    out = np.array(targets, dtype=float)
    out[3:kernel.HEADER_SIZE] = np.asarray(signs, dtype=float)
    return out


def TargetEnds(targets: np.ndarray):
    """(a, b, phase_offsets, network block) that ``targets`` blends to."""
    layout = kernel.TargetsLayout(targets)
    coef = kernel.BlendEnd(targets, layout.coefficients).reshape(
        2, NUM_LEGS, -1)
    return (coef[0], coef[1], kernel.BlendEnd(targets, layout.offsets),
            kernel.BlendEnd(targets, layout.network))
