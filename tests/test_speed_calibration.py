"""The speed calibration (cpg_drake/robot/speed_calibration.py) and the
CPG commander striding with it (fixed inputs, one event at a time)."""

import json

import numpy as np
import pytest

from cpg_drake.control.commands import GaitIndex
from cpg_drake.control.cpg_commander import (CpgCommander, CpgConfig,
                                             LibraryCoefficients,
                                             MakeCpgParams, StrideSpeed)
from cpg_drake.cpg.gaits import GAITS
from cpg_drake.cpg.params import TargetEnds
from cpg_drake.robot.klibrary import LoadKLibrary
from cpg_drake.robot.speed_calibration import (FitCalibration,
                                               LoadSpeedCalibrations,
                                               SpeedCalibration)

# Body speeds 1.2x the stride at 0.2, 1.1x at 0.5, 1.0x at 1.0.
TABLE = SpeedCalibration("trot", (0.2, 0.5, 1.0), (0.24, 0.55, 1.0))


@pytest.mark.parametrize("speed, stride", [
    (0.24, 0.2), (0.55, 0.5), (1.0, 1.0),
    # Between points, linear: (0.4 - 0.24) / (0.55 - 0.24) of 0.2..0.5.
    (0.4, 0.2 + 0.3 * 0.16 / 0.31),
    # Below and above the table, the end points' ratio.
    (0.12, 0.1), (0.0, 0.0), (1.5, 1.5)])
def test_the_stride_inverts_the_measured_speeds(speed, stride):
    assert TABLE.Stride(speed) == pytest.approx(stride)


def test_a_fit_pools_points_where_the_speed_does_not_rise():
    fit = FitCalibration("bound", [0.5, 0.3, 0.4, 0.6], [0.6, 0.4, 0.36, 0.7])
    # 0.3 -> 0.40 and 0.4 -> 0.36 fall: pooled into (0.35, 0.38).
    assert fit.stride_mps == pytest.approx((0.35, 0.5, 0.6))
    assert fit.speed_mps == pytest.approx((0.38, 0.6, 0.7))


@pytest.mark.parametrize("strides, speeds, message", [
    ((0.2, 0.5), (0.3,), "same length"),
    ((0.2, 0.5), (0.3, 0.25), "must rise"),
    ((0.0, 0.5), (0.1, 0.6), "positive"),
    ((0.2, float("nan")), (0.3, 0.6), "non-finite")])
def test_a_bad_table_is_named(strides, speeds, message):
    with pytest.raises(ValueError, match=message):
        SpeedCalibration("pace", strides, speeds)


def test_a_bad_file_is_named(tmp_path):
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps({"gaits": {"trot": {"stride_mps": [0.5]}}}))
    with pytest.raises(ValueError, match="calibration.json.*trot"):
        LoadSpeedCalibrations(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        LoadSpeedCalibrations(path)


def test_every_gait_has_a_shipped_calibration_near_its_stride():
    calibrations = LoadSpeedCalibrations()
    assert set(calibrations) == set(GAITS)
    for c in calibrations.values():
        ratio = np.asarray(c.speed_mps) / np.asarray(c.stride_mps)
        assert np.all((ratio > 0.7) & (ratio < 1.4)), c


# --- The commander with the calibration ------------------------------------

def _Commander(gait="trot", speed=0.5, gaits=()):
    config = CpgConfig(gait=gait, speed_calibration=True)
    commander = CpgCommander(config, MakeCpgParams(config, speed), speed,
                             gaits=gaits, update_period_s=0.1)
    context = commander.CreateDefaultContext()
    state = [context.get_discrete_state(i).get_value() for i in range(6)]
    return config, commander, state[0], state[1], state[2:]


def test_the_commander_strides_at_the_calibrated_speed():
    calibrations = LoadSpeedCalibrations()
    config, commander, k, seen, targets = _Commander(speed=0.5)
    trot = calibrations["trot"]
    assert k[1] == 0.5 and k[2] == pytest.approx(trot.Stride(0.5))
    # A speed command, then a boost of 0.05 m/s on the calibrated stride.
    k, seen, targets = commander.Step(1.0, [GaitIndex("trot"), 0.8],
                                      [0.0, 0.0], k, seen, targets)
    assert k[2] == pytest.approx(trot.Stride(0.8))
    k, seen, targets = commander.Step(1.1, [GaitIndex("trot"), 0.8],
                                      [0.05, 0.0], k, seen, targets)
    assert k[2] == pytest.approx(trot.Stride(0.8) + 0.05)
    a, _ = LibraryCoefficients(LoadKLibrary("trot"), trot.Stride(0.8) + 0.05,
                               config.step_height_m)
    for j, P in enumerate(targets):
        np.testing.assert_allclose(TargetEnds(P)[0], a[j])


def test_a_gait_command_carries_the_boost_onto_the_new_gaits_stride():
    calibrations = LoadSpeedCalibrations()
    _, commander, k, seen, targets = _Commander(speed=0.5, gaits=["bound"])
    k, seen, targets = commander.Step(0.5, [GaitIndex("trot"), 0.5],
                                      [0.04, 0.0], k, seen, targets)
    k, seen, targets = commander.Step(1.0, [GaitIndex("bound"), 0.5],
                                      [0.04, 0.0], k, seen, targets)
    assert k[0] == GaitIndex("bound") and k[1] == 0.5
    assert k[2] == pytest.approx(calibrations["bound"].Stride(0.5) + 0.04)


def test_without_calibration_the_stride_is_the_command():
    assert StrideSpeed(None, "bound", 0.43) == 0.43
    config = CpgConfig(gait="trot")
    plain = CpgCommander(config, MakeCpgParams(config, 0.5), 0.5)
    assert plain.CreateDefaultContext().get_discrete_state(0).get_value()[2] \
        == 0.5


def test_a_calibration_file_of_ones_own_is_the_one_strided_with(tmp_path):
    """cpg.speed_calibration_file: the commander strides by that file's
    table (here the trot's body at twice its stride), not the shipped one;
    a file that is not there is named."""
    from cpg_drake.control.cpg_commander import StrideCalibrations
    from cpg_drake.robot.speed_calibration import WriteSpeedCalibrations
    path = tmp_path / "mine.json"
    WriteSpeedCalibrations(path, {"trot": SpeedCalibration(
        "trot", (0.2, 0.6), (0.4, 1.2))})
    config = CpgConfig(gait="trot", speed_calibration=True,
                       speed_calibration_file=str(path))
    calibrations = StrideCalibrations(config)
    assert StrideSpeed(calibrations, "trot", 0.8) == pytest.approx(0.4)
    commander = CpgCommander(config, MakeCpgParams(config, 0.8), 0.8,
                             update_period_s=0.1)
    k = commander.get_k_vector_output_port().Eval(
        commander.CreateDefaultContext())
    assert k[2] == pytest.approx(0.4)
    with pytest.raises(ValueError, match="nope.json"):
        StrideCalibrations(CpgConfig(
            gait="trot", speed_calibration=True,
            speed_calibration_file=str(tmp_path / "nope.json")))
    # The walk is not in that file: named.
    with pytest.raises(ValueError, match="no calibration for the walk"):
        StrideCalibrations(config, ["walk"])
