"""A second CPG model on the same robot (beyond the paper, issue 15): coupled
Hopf oscillators in polar form, the CPG of Righetti and Ijspeert (ICRA
2008) as Bellegarda and Ijspeert's CPG-RL (2022) writes it, driving the
same k-library joint patterns as the paper's units.

One oscillator per leg i (LF, RF, LH, RH), state (r_i, θ_i):

    ṙ_i = α (μ - r_i²) r_i
    θ̇_i = ω_i + Σ_{j≠i} r_j w sin(θ_j - θ_i - Φ_ij) + (ω_i / ω) u_i

* ω_i switches with the half of the cycle (CPG-RL's convention): swing
  while sin θ_i > 0 (θ_i in (0, π) mod 2π) at ω_swing = ω / (2 (1 - β)),
  stance otherwise at ω_stance = ω / (2 β), so that on the limit cycle
  stance takes β T and swing (1 - β) T (ω = 2π / T, β the duty factor).
  Touchdown is θ_i = π, lift-off θ_i = 0.
* Φ_ij = 2π (f_j - f_i), from the gait's leg offsets f (Table I: leg i runs
  q(t + f_i T)); w is the same for every pair (all to all).
* u_i is the ``phase_feedback`` input, in rad/s of the gait phase 2π s_i
  (as the paper's units take it); the factor ω_i / ω turns it into rad/s of
  θ_i, so a feedback moves the gait phase exactly as in a CpgUnit.

The gait phase s_i in [0, 1) (touchdown at 0, stance for s < β; the
``phase`` output) is θ_i mapped piecewise linearly,

    s = β (θ - π) / π              for θ in [π, 2π)   (stance)
    s = β + (1 - β) θ / π          for θ in [0, π)    (swing),

so on the free limit cycle s advances at 1/T and s_i - s_j keeps the gait's
offsets. The system integrates the same equations in that coordinate,
ψ_i = 2π s_i (θ_i = G(ψ_i) the inverse map, ``AngleFromPhase``):

    ψ̇_i = ω + (ω / ω_i) Σ_{j≠i} r_j w sin(θ_j - θ_i - Φ_ij) + u_i,

because 2π ds/dθ = ω / ω_i. In θ the switch of ω_i at touchdown and
lift-off is a jump of the rate that an explicit integrator at the plant's
1 ms step carries past the switch (an error of up to (ω_swing - ω_stance)
× 1 ms in θ at every switch: 0.0025 of a cycle for the walk); in ψ only
the small coupling term switches.

Every joint command is the k-library Fourier pattern of the
paper's units evaluated at that phase (so the foot paths and the IK are the
same, and only the rhythm generator differs), its oscillating part scaled
by the amplitude ρ_i = r_i / √μ (1 on the cycle), plus a reflex offset:

    q_ki = a_0ki + ρ_i Σ_n (a_nki cos 2πn s_i + b_nki sin 2πn s_i) + Δ_ki
    Δ̇_ki = -λ Δ_ki + reflex_ki

for joint type k and leg i. The reflex (rad/s of joint angle, the same
input a CpgUnit takes) builds and fades with the rate λ = τ (1 + c) of the
paper's units (``CpgUnit.ReflexTimeConstant``), the first-order response
that ``cpg_drake.control.foot_offsets.FootOffsetReflex`` inverts; so the
reflex modules and the foot-offset modules work unchanged.

Run-time changes: the system reads the ``CpgCommander``'s four targets
vectors (``cpg_drake.cpg.params``): each joint type's coefficient blend,
the leg offsets' blend (into Φ_ij; the oscillators then follow through the
coupling, which is how a gait transition happens) and ω from the network
block (W, α, τ of the paper's network are ignored). The duty factor β is
not in the targets: it follows the gait of the commander's ``k_vector``
through a critically damped second-order filter (its state is part of the
system's, so β stays C¹ through a gait change; the gait phases ψ do not
move with it, the Hopf angles θ = G(ψ) do).

Beyond CPG-RL, for the §II-C experiment only: the ``oscillator_input``
port takes the Fig. 3 kicks, in rad/s, into each oscillator's Cartesian
coordinate X_i = r_i cos ψ_i, the coordinate that neuron i of the paper's
network holds on its cycle (x_i = cos φ_1i): Ẋ_i += p_i, i.e.
ṙ_i += p_i cos ψ_i and ψ̇_i += -p_i sin ψ_i / r_i.

The arithmetic is one compiled kernel (``EvaluateHopf``, numba), the same
evaluation for the derivatives and the commands.
"""

from __future__ import annotations

import dataclasses
import math
import typing

import numba
import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from cpg_drake.cpg import kernel
from cpg_drake.cpg.gaits import GAITS, NUM_LEGS
from cpg_drake.cpg.params import CpgParams, MakeTargets

NUM_JOINT_TYPES = 4
JOINT_TYPE_NAMES = ("hip_roll", "hip_pitch", "knee", "ankle")
NUM_JOINTS = NUM_JOINT_TYPES * NUM_LEGS
# State: r (4), ψ (4, the gait phases 2π s, unwrapped), Δ (16, [joint
# type, leg]), β, β̇.
R0 = 0
PSI0 = R0 + NUM_LEGS
DELTA0 = PSI0 + NUM_LEGS
BETA0 = DELTA0 + NUM_JOINTS
STATE_SIZE = BETA0 + 2
# The kernel's scalar parameters: μ, α, w, λ, k_β, β at start.
_PARAM_SIZE = 6
_BETA_MIN, _BETA_MAX = 0.05, 0.95
_TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class HopfParams:
    """Parameters of the Hopf CPG (see the module).

    Attributes:
        duty_factor: β at start (fraction of T in stance).
        reflex_rate_per_s: λ, the rate at which a reflex offset builds and
            fades (the paper's units': ``ReflexRate``).
        mu: μ; the amplitude on the limit cycle is √μ.
        convergence: α of the amplitude equation (1/s).
        coupling: w, the coupling weight of every pair of legs (1/s). With
            β ≠ 0.5 the constant biases Φ_ij cannot hold on the designed
            cycle (the legs' θ-lags wobble as ω_i switches), so a stronger
            coupling pulls the gait phases off Table I's lags: 0.25 keeps
            the walk's (β = 0.75) within 10°; see docs/hopf.md.
        duty_factors: β of each gait of Table I, in ``GAITS`` order, for a
            gait the ``k_vector`` input commands; empty: β stays at
            ``duty_factor``.
        duty_rate_per_s: k of the β filter β̈ = k² (β* - β) - 2k β̇ (95% of
            a change in 4.7 / k).
    """

    duty_factor: float
    reflex_rate_per_s: float
    mu: float = 1.0
    convergence: float = 50.0
    coupling: float = 0.25
    duty_factors: tuple = ()
    duty_rate_per_s: float = 6.0

    def __post_init__(self):
        for name, low in (("mu", 0.0), ("convergence", 0.0),
                          ("reflex_rate_per_s", 0.0),
                          ("duty_rate_per_s", 0.0)):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > low):
                raise ValueError(f"HopfParams: {name} must be > {low:g}, "
                                 f"got {value!r}")
        if not (np.isfinite(self.coupling) and self.coupling >= 0):
            raise ValueError(f"HopfParams: coupling must be >= 0, got "
                             f"{self.coupling!r}")
        duties = tuple(float(d) for d in self.duty_factors)
        for d in (self.duty_factor, *duties):
            if not (np.isfinite(d) and _BETA_MIN <= d <= _BETA_MAX):
                raise ValueError(f"HopfParams: duty factors must be in "
                                 f"[{_BETA_MIN}, {_BETA_MAX}], got {d!r}")
        if duties and len(duties) != len(GAITS):
            raise ValueError(f"HopfParams: duty_factors needs one value per "
                             f"gait {tuple(GAITS)}, got {len(duties)}")
        object.__setattr__(self, "duty_factor", float(self.duty_factor))
        object.__setattr__(self, "duty_factors", duties)

    def Packed(self) -> np.ndarray:
        """The kernel's parameter vector."""
        return np.array([self.mu, self.convergence, self.coupling,
                         self.reflex_rate_per_s, self.duty_rate_per_s,
                         self.duty_factor])


def ReflexRate(params: CpgParams) -> float:
    """λ = τ (1 + c) of a CpgUnit built with ``params`` (1 /
    ``CpgUnit.ReflexTimeConstant()``)."""
    rates = params.network.Rates(params.period)
    return float(np.mean(rates) * (1.0 + params.regulation_gain))


def PhaseFromAngle(theta, duty_factor):
    """The gait phase s in [0, 1) of Hopf phases θ (touchdown at θ = π)."""
    th = np.mod(np.asarray(theta, dtype=float), _TWO_PI)
    swing = (th > 0.0) & (th < math.pi)
    stance_th = np.where(th >= math.pi, th, th + _TWO_PI)
    s = np.where(swing, duty_factor + (1.0 - duty_factor) * th / math.pi,
                 duty_factor * (stance_th - math.pi) / math.pi)
    return np.mod(s, 1.0)


def AngleFromPhase(phase, duty_factor):
    """The Hopf phase θ in [0, 2π) of gait phases s (inverse of
    ``PhaseFromAngle``)."""
    s = np.mod(np.asarray(phase, dtype=float), 1.0)
    return np.where(s < duty_factor, math.pi + math.pi * s / duty_factor,
                    math.pi * (s - duty_factor) / (1.0 - duty_factor))


def InitialHopfState(params: HopfParams, phase_offsets) -> np.ndarray:
    """The state on the limit cycle at t = 0: r = √μ, gait phase s_i = f_i
    (ψ_i = 2π f_i), no reflex offset, β at rest."""
    z = np.zeros(STATE_SIZE)
    z[R0:R0 + NUM_LEGS] = math.sqrt(params.mu)
    z[PSI0:PSI0 + NUM_LEGS] = _TWO_PI * np.asarray(phase_offsets, float)
    z[BETA0] = params.duty_factor
    return z


@numba.njit(cache=True, nogil=True)
def _BlendOne(P, o, n, k, t):
    """(value, rate) of component k of the n-vector blend at P[o:]."""
    t0 = P[o]
    d = P[o + 1]
    has_rate = P[o + 2] != 0.0
    s = o + 3
    start = P[s + k]
    end = P[s + n + k]
    rate0 = P[s + 2 * n + k] if has_rate else 0.0
    if d <= 0.0 or t >= t0 + d:
        return end, 0.0
    if t <= t0:
        return start, rate0
    u = (t - t0) / d
    h01 = u * u * (3.0 - 2.0 * u)
    dh01 = 6.0 * u * (1.0 - u) / d
    h10d = u * (1.0 - u) ** 2 * d
    dh10d = (1.0 - u) * (1.0 - 3.0 * u)
    return (start + h01 * (end - start) + h10d * rate0,
            dh01 * (end - start) + dh10d * rate0)


@numba.njit(cache=True, nogil=True)
def EvaluateHopf(t, z, reflex, feedback, kick, P0, P1, P2, P3, prm, duties,
                 gait, rates, command):
    """The Hopf CPG's state rates and joint commands (see the module).

    Args:
        t: Time (s).
        z: State [r (4); ψ (4); Δ (16); β; β̇].
        reflex: Reflex joint rates (16, [joint type, leg]), rad/s.
        feedback: Phase feedback u_i (4), rad/s of the gait phase.
        kick: Oscillator input p_i (4), rad/s into X_i = r_i cos 2π s_i.
        P0..P3: The targets vectors of the four joint types (hip roll,
            hip pitch, knee, ankle); the leg offsets and ω are read from P0.
        prm: [μ, α, w, λ, k_β, β at start] (``HopfParams.Packed``).
        duties: β of each gait (GAITS order); empty: none.
        gait: The commanded gait's index into ``duties``, or -1.
        rates: Output, the state rates (``STATE_SIZE``).
        command: Output, [θ_k (4); θ̇_k (4)] for k = 0..3, stacked (32).

    Returns:
        False if an input is not finite (outputs then unspecified).
    """
    total = 0.0
    for i in range(NUM_JOINTS):
        total += reflex[i]
    for i in range(NUM_LEGS):
        total += feedback[i] + kick[i]
    if not math.isfinite(total):
        return False
    mu = prm[0]
    alpha = prm[1]
    w = prm[2]
    lam = prm[3]
    kb = prm[4]
    # Duty factor: β follows the commanded gait's, C¹.
    beta_target = prm[5]
    if gait >= 0 and gait < duties.size:
        beta_target = duties[gait]
    beta_raw = z[BETA0]
    beta_dot = z[BETA0 + 1]
    rates[BETA0] = beta_dot
    rates[BETA0 + 1] = kb * kb * (beta_target - beta_raw) - 2.0 * kb * beta_dot
    beta = min(max(beta_raw, _BETA_MIN), _BETA_MAX)
    N = int(P0[0])
    m = N + 1
    nc = 2 * NUM_LEGS * m
    o_c = kernel.HEADER_SIZE
    o_f = o_c + 3 + 3 * nc
    o_n = o_f + 3 + 3 * NUM_LEGS
    off = np.empty(NUM_LEGS)
    doff = np.empty(NUM_LEGS)
    kernel._BlendAt(P0, o_f, NUM_LEGS, t, off, doff)
    omega, _ = _BlendOne(P0, o_n, kernel.NETWORK_SIZE,
                         kernel.NETWORK_SIZE - 1, t)
    root_mu = math.sqrt(mu)
    theta = np.empty(NUM_LEGS)
    scale = np.empty(NUM_LEGS)
    for i in range(NUM_LEGS):
        # θ_i = G(ψ_i): the Hopf angle of the gait phase; ω / ω_i =
        # 2π ds/dθ, the factor from θ-rates to ψ-rates.
        si = (z[PSI0 + i] / (2.0 * math.pi)) % 1.0
        if si < beta:
            theta[i] = math.pi + math.pi * si / beta
            scale[i] = 2.0 * beta
        else:
            theta[i] = math.pi * (si - beta) / (1.0 - beta)
            scale[i] = 2.0 * (1.0 - beta)
    psi_dot = np.empty(NUM_LEGS)
    rho = np.empty(NUM_LEGS)
    rho_dot = np.empty(NUM_LEGS)
    for i in range(NUM_LEGS):
        r = z[R0 + i]
        psi = z[PSI0 + i]
        coupling = 0.0
        for j in range(NUM_LEGS):
            if j != i:
                bias = 2.0 * math.pi * (off[j] - off[i])
                coupling += z[R0 + j] * w * math.sin(
                    theta[j] - theta[i] - bias)
        # θ̇_i = ω_i + coupling + (ω_i / ω) u_i, in ψ: ω + (ω / ω_i)
        # coupling + u_i; the kick enters X = r cos ψ.
        dpsi = omega + scale[i] * coupling + feedback[i] - kick[i] * \
            math.sin(psi) / max(r, 1e-3)
        r_dot = alpha * (mu - r * r) * r + kick[i] * math.cos(psi)
        rates[R0 + i] = r_dot
        rates[PSI0 + i] = dpsi
        psi_dot[i] = dpsi
        rho[i] = r / root_mu
        rho_dot[i] = r_dot / root_mu
    b0 = NUM_LEGS * m
    coef = np.empty(nc)
    dcoef = np.empty(nc)
    for k in range(NUM_JOINT_TYPES):
        if k == 0:
            P = P0
        elif k == 1:
            P = P1
        elif k == 2:
            P = P2
        else:
            P = P3
        moving = kernel._BlendAt(P, o_c, nc, t, coef, dcoef)
        for i in range(NUM_LEGS):
            psi = z[PSI0 + i]
            wave = 0.0
            wave_dot = 0.0
            extra = 0.0
            for n in range(1, m):
                c = math.cos(n * psi)
                sn = math.sin(n * psi)
                A = coef[i * m + n]
                B = coef[b0 + i * m + n]
                wave += A * c + B * sn
                wave_dot += n * psi_dot[i] * (B * c - A * sn)
                if moving:
                    extra += dcoef[i * m + n] * c + dcoef[b0 + i * m + n] * sn
            q = k * NUM_LEGS + i
            delta = z[DELTA0 + q]
            delta_dot = -lam * delta + reflex[q]
            rates[DELTA0 + q] = delta_dot
            theta = coef[i * m] + rho[i] * wave + delta
            theta_dot = rho_dot[i] * wave + rho[i] * wave_dot + delta_dot
            if moving:
                theta_dot += dcoef[i * m] + rho[i] * extra
            command[2 * NUM_LEGS * k + i] = theta
            command[2 * NUM_LEGS * k + NUM_LEGS + i] = theta_dot
    return True


def WarmUp() -> None:
    """Compiles (or loads from numba's cache) the kernel now, outside any
    timed simulation."""
    global _WARM
    if _WARM:
        return
    kernel.WarmUp()
    n = 1
    nc = kernel.CoefficientSize(n)
    P = kernel.PackTargets(
        n, 1.0, 0.1, np.ones(NUM_LEGS),
        (0.0, 0.0, np.zeros(nc), np.zeros(nc), None),
        (0.0, 0.0, np.zeros(NUM_LEGS), np.zeros(NUM_LEGS), None),
        (0.0, 0.0, np.ones(kernel.NETWORK_SIZE),
         np.ones(kernel.NETWORK_SIZE), None))
    z = np.zeros(STATE_SIZE)
    z[R0:R0 + NUM_LEGS] = 1.0
    z[BETA0] = 0.5
    # The context's state vector reaches the kernel read-only.
    z.setflags(write=False)
    EvaluateHopf(0.0, z, np.zeros(NUM_JOINTS), np.zeros(NUM_LEGS),
                 np.zeros(NUM_LEGS), P, P, P, P,
                 np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.5]), np.zeros(0), -1,
                 np.zeros(STATE_SIZE), np.zeros(2 * NUM_JOINTS))
    _WARM = True


_WARM = False
_NO_LEGS = np.zeros(NUM_LEGS)
_NO_JOINTS = np.zeros(NUM_JOINTS)


class HopfCpg(LeafSystem):
    """Coupled Hopf oscillators in polar form (Righetti and Ijspeert 2008;
    CPG-RL) driving the k-library joint patterns of all four joint types
    (see the module): a drop-in for the paper's four ``CpgUnit``s.

    .. pydrake_system::

        name: HopfCpg
        input_ports:
        - targets_hip_roll
        - targets_hip_pitch
        - targets_knee
        - targets_ankle
        - reflex
        - phase_feedback
        - k_vector
        - oscillator_input
        output_ports:
        - desired_state
        - desired_state_hip_roll
        - desired_state_hip_pitch
        - desired_state_knee
        - desired_state_ankle
        - position
        - phase
        - cpg_state

    Ports:
        targets_<joint> (``TargetsSize(N)``): that joint type's targets
            vector (``CpgCommander``); the coefficient blend is used, and
            from ``targets_hip_roll`` the leg offsets and ω; unconnected:
            the joint type's own ``CpgParams``, fixed.
        reflex (16): reflex joint rates, [joint type, leg] layout (rad/s;
            ``ReflexSum``); unconnected: zero. Non-finite values raise.
        phase_feedback (4): u_i, rad/s on each leg's gait phase (as a
            CpgUnit's); unconnected: zero.
        k_vector (4): the commander's k vector; its first entry (the gait
            index) picks the duty factor; unconnected: β stays.
        oscillator_input (4): the §II-C kicks, rad/s into X_i (see the
            module); unconnected: zero.
        desired_state (32): per joint type [θ (4); θ̇ (4)], stacked in
            JOINT_TYPES order: what the four CpgUnits' ``desired_state``
            ports make through ``cpg_desired_states``.
        desired_state_<joint> (8): one joint type's [θ (4); θ̇ (4)].
        position (16): the commanded angles, [joint type, leg].
        phase (4): each leg's gait phase s_i in [0, 1) (touchdown at 0,
            stance for s < β).
        cpg_state (``STATE_SIZE``): [r (4); ψ (4, unwrapped); Δ (16); β;
            β̇].

    Its default state is on the limit cycle at t = 0 with the gait phases
    at the leg offsets.
    """

    def __init__(self, unit_params: typing.Sequence[CpgParams],
                 params: HopfParams, name: str = "hopf_cpg"):
        """
        Args:
            unit_params: The four joint types' ``CpgParams`` (their
                coefficients, offsets and period are the default targets).
            params: The oscillators' parameters.
        """
        super().__init__()
        if len(unit_params) != NUM_JOINT_TYPES:
            raise ValueError(f"HopfCpg needs one CpgParams per joint type "
                             f"{JOINT_TYPE_NAMES}, got {len(unit_params)}")
        sizes = {p.num_harmonics for p in unit_params}
        if len(sizes) != 1:
            raise ValueError(f"HopfCpg: the joint types have different "
                             f"numbers of harmonics {sorted(sizes)}")
        self.set_name(name)
        WarmUp()
        self._params = params
        self._unit_params = tuple(unit_params)
        self._num_harmonics = sizes.pop()
        self._packed = params.Packed()
        self._duties = np.asarray(params.duty_factors, dtype=float)
        # Writable like the ports' values: numba compiles one signature.
        self._default_targets = [MakeTargets(p) for p in unit_params]
        z0 = InitialHopfState(params, unit_params[0].phase_offsets)
        self.DeclareContinuousState(BasicVector(z0))
        size = kernel.TargetsSize(self._num_harmonics)
        self._targets_ports = [
            self.DeclareVectorInputPort(f"targets_{joint}", size)
            for joint in JOINT_TYPE_NAMES]
        self._reflex_port = self.DeclareVectorInputPort("reflex", NUM_JOINTS)
        self._feedback_port = self.DeclareVectorInputPort("phase_feedback",
                                                          NUM_LEGS)
        self._k_port = self.DeclareVectorInputPort("k_vector", 4)
        self._kick_port = self.DeclareVectorInputPort("oscillator_input",
                                                      NUM_LEGS)
        self._rates = np.zeros(STATE_SIZE)
        self._command = np.zeros(2 * NUM_JOINTS)
        self._desired_port = self.DeclareVectorOutputPort(
            "desired_state", 2 * NUM_JOINTS, self._CalcDesiredState)
        self._per_joint_ports = [
            self.DeclareVectorOutputPort(
                f"desired_state_{joint}", 2 * NUM_LEGS,
                lambda context, output, k=k: output.SetFromVector(
                    self._desired_port.Eval(context)[
                        2 * NUM_LEGS * k:2 * NUM_LEGS * (k + 1)]))
            for k, joint in enumerate(JOINT_TYPE_NAMES)]
        self._position_port = self.DeclareVectorOutputPort(
            "position", NUM_JOINTS, self._CalcPosition)
        self._phase_port = self.DeclareVectorOutputPort(
            "phase", NUM_LEGS, self._CalcPhase,
            prerequisites_of_calc={self.xc_ticket()})
        self._state_port = self.DeclareVectorOutputPort(
            "cpg_state", STATE_SIZE, self._CalcState,
            prerequisites_of_calc={self.xc_ticket()})

    # --- Port accessors (Drake style). ---

    def get_targets_input_port(self, k: int):
        """The targets of joint type k (JOINT_TYPES[k])."""
        return self._targets_ports[k]

    def get_reflex_input_port(self):
        return self._reflex_port

    def get_phase_feedback_input_port(self):
        return self._feedback_port

    def get_k_vector_input_port(self):
        return self._k_port

    def get_oscillator_input_port(self):
        return self._kick_port

    def get_desired_state_output_port(self, k: int | None = None):
        """All 32 desired states, or joint type k's 8."""
        return self._desired_port if k is None else self._per_joint_ports[k]

    def get_position_output_port(self):
        return self._position_port

    def get_phase_output_port(self):
        return self._phase_port

    def get_cpg_state_output_port(self):
        return self._state_port

    # --- Parameters and queries. ---

    @property
    def params(self) -> HopfParams:
        """The oscillators' parameters."""
        return self._params

    @property
    def unit_params(self) -> tuple:
        """The four joint types' default ``CpgParams``."""
        return self._unit_params

    @property
    def num_harmonics(self) -> int:
        return self._num_harmonics

    def ReflexTimeConstant(self) -> float:
        """1/λ: how fast a reflex offset builds and fades."""
        return 1.0 / self._params.reflex_rate_per_s

    def Amplitudes(self, context) -> np.ndarray:
        """r_i of each leg."""
        return context.get_continuous_state_vector().CopyToVector()[
            R0:R0 + NUM_LEGS]

    def GaitPhases(self, context) -> np.ndarray:
        """ψ_i = 2π s_i of each leg (rad, unwrapped; the state)."""
        return context.get_continuous_state_vector().CopyToVector()[
            PSI0:PSI0 + NUM_LEGS]

    def Angles(self, context) -> np.ndarray:
        """θ_i of each leg, the Hopf angle in [0, 2π) (``AngleFromPhase``
        of the gait phase)."""
        return AngleFromPhase(self.GaitPhases(context) / _TWO_PI,
                              self.DutyFactor(context))

    def DutyFactor(self, context) -> float:
        """β in force."""
        z = context.get_continuous_state_vector().CopyToVector()
        return float(np.clip(z[BETA0], _BETA_MIN, _BETA_MAX))

    # --- Dynamics. ---

    def _Evaluate(self, context, rates, command) -> None:
        """Runs the compiled ``EvaluateHopf`` into rates and command."""
        t = context.get_time()
        targets = [port.Eval(context) if port.HasValue(context) else default
                   for port, default in zip(self._targets_ports,
                                            self._default_targets)]
        reflex = (self._reflex_port.Eval(context)
                  if self._reflex_port.HasValue(context) else _NO_JOINTS)
        feedback = (self._feedback_port.Eval(context)
                    if self._feedback_port.HasValue(context) else _NO_LEGS)
        kick = (self._kick_port.Eval(context)
                if self._kick_port.HasValue(context) else _NO_LEGS)
        gait = (int(round(self._k_port.Eval(context)[0]))
                if self._k_port.HasValue(context) else -1)
        if not EvaluateHopf(
                t, context.get_continuous_state_vector().get_value(), reflex,
                feedback, kick, *targets, self._packed, self._duties, gait,
                rates, command):
            raise RuntimeError(
                f"HopfCpg '{self.get_name()}': non-finite reflex, phase or "
                f"oscillator input at t = {t:.4f} s: "
                f"{np.asarray(reflex).tolist()}, "
                f"{np.asarray(feedback).tolist()}, "
                f"{np.asarray(kick).tolist()}")

    def DoCalcTimeDerivatives(self, context, derivatives):
        self._Evaluate(context, derivatives.get_mutable_vector()
                       .get_mutable_value(), self._command)

    def _CalcDesiredState(self, context, output):
        self._Evaluate(context, self._rates, output.get_mutable_value())

    def _CalcPosition(self, context, output):
        stacked = self._desired_port.Eval(context).reshape(
            NUM_JOINT_TYPES, 2, NUM_LEGS)
        output.SetFromVector(stacked[:, 0, :].reshape(-1))

    def _CalcPhase(self, context, output):
        psi = context.get_continuous_state_vector().CopyToVector()[
            PSI0:PSI0 + NUM_LEGS]
        output.SetFromVector(np.mod(psi / _TWO_PI, 1.0))

    def _CalcState(self, context, output):
        output.SetFromVector(
            context.get_continuous_state_vector().CopyToVector())
