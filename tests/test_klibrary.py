import numpy as np
import pytest

from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import GAITS, LEGS
from cpg_drake.robot.kinematics import DEFAULT_LEG_GEOMETRY, FootPosition
from cpg_drake.robot.klibrary import (GAIT_MOTIONS, BuildKLibrary, KLibrary,
                                LibraryPath, LoadKLibrary)
from cpg_drake.robot.leg_motion import (FootPositions, FootTrajectory,
                                  JointPatterns, LegMotionDesign,
                                  PatternCoefficients)


def test_foot_trajectory_stance_and_swing():
    T, beta, v, h = 0.5, 0.55, 1.0, 0.08
    u = np.linspace(0, 1, 2001, endpoint=False)
    x, lift = FootTrajectory(u, v, h, T, beta)
    stance = u < beta
    # Stance: on the ground, moving backward at the commanded speed.
    assert np.all(lift[stance] == 0)
    dxdt = np.gradient(x, u * T)
    np.testing.assert_allclose(dxdt[stance][5:-5], -v, rtol=1e-6)
    assert x.max() - x.min() == pytest.approx(v * beta * T, rel=0.2)
    # Swing: lifts to the step height and lands with the ground's speed.
    assert lift.max() == pytest.approx(h, rel=1e-3)
    assert dxdt[-2] == pytest.approx(-v, rel=0.05)


def test_fourier_patterns_reproduce_the_designed_foot_path():
    T, beta, v, h = 0.5, 0.55, 1.0, 0.08
    design = LegMotionDesign()
    a, b = PatternCoefficients(v, h, T, beta, design)
    assert a.shape == (4, 4, 7)
    u = np.arange(256) / 256
    for leg in range(4):
        q = np.stack([FourierSeries(a[j, leg], b[j, leg], T).Evaluate(u * T)
                      for j in range(4)], axis=1)
        p = FootPosition(LEGS[leg], q, design.slider_preload_m)
        target = FootPositions(leg, u, v, h, T, beta, design,
                               DEFAULT_LEG_GEOMETRY)
        assert np.max(np.abs(p - target)) < 2e-3       # 6 harmonics: < 2 mm
    # Hip roll is nearly constant in straight walking (it only follows the
    # swing lift through the lateral foot offset): |a1| is far below the
    # CpgUnit's reflex-gain floor, which is why the floor exists.
    assert np.max(np.abs(a[0, :, 1])) < 0.01


def test_front_and_hind_knees_mirror():
    _, q = JointPatterns(0.0, 0.08, 0.5, 0.55)
    knee = q[:, 2, :]
    assert np.all(knee[:, :2] < 0) and np.all(knee[:, 2:] > 0)


def test_library_round_trip_and_interpolation(tmp_path):
    lib = BuildKLibrary("trot", speeds=(0.0, 0.5, 1.0),
                        step_heights=(0.04, 0.08))
    path = tmp_path / "trot.npz"
    lib.Save(path)
    back = KLibrary.Load(path)
    np.testing.assert_array_equal(back.a, lib.a)
    assert back.design == lib.design
    a, b = back.Coefficients(0.5, 0.08)
    np.testing.assert_array_equal(a, lib.a[1, 1])
    a_mid, _ = back.Coefficients(0.75, 0.06)
    np.testing.assert_allclose(a_mid, lib.a[1:, :].mean(axis=(0, 1)))
    a_near, _ = back.Coefficients(0.7, 0.07, interpolate=False)
    np.testing.assert_array_equal(a_near, lib.a[1, 1])


def test_bad_library_files(tmp_path):
    lib = BuildKLibrary("trot", speeds=(0.0, 0.5), step_heights=(0.08,))
    with pytest.raises(ValueError, match="outside the trot k-library range"):
        lib.Coefficients(2.0, 0.08)
    with pytest.raises(ValueError, match="k-library file not found"):
        KLibrary.Load(tmp_path / "nope.npz")
    path = tmp_path / "lib.npz"
    lib.Save(path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        KLibrary.Load(path)
    np.savez(path, a=np.zeros(3))
    with pytest.raises(ValueError, match="missing arrays"):
        KLibrary.Load(path)


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_shipped_libraries(gait):
    lib = LoadKLibrary(gait)
    motion = GAIT_MOTIONS[gait]
    assert lib.gait == gait and lib.period == motion.period
    assert lib.speed_range == (0.0, pytest.approx(motion.max_speed))
    assert LibraryPath(gait).stat().st_mode & 0o044   # readable when shipped
