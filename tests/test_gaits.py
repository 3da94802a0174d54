import numpy as np
import pytest

from cpg_drake.cpg.gaits import GAITS, LEGS, Gait, GetGait


def test_table_one_gaits_and_leg_order():
    assert LEGS == ("LF", "RF", "LH", "RH")
    assert set(GAITS) == {"walk", "trot", "pace", "jump", "bound", "pronk"}
    # Table I, as fractions of T.
    assert GetGait("walk").phase_offsets == (0.0, 0.5, 0.25, 0.75)
    assert GetGait("jump").phase_offsets == (0.25, 0.25, 0.0, 0.0)
    assert GetGait("pronk").phase_offsets == (0.0, 0.0, 0.0, 0.0)


def test_pairings():
    trot = GetGait("trot").phase_offsets
    assert trot[0] == trot[3] and trot[1] == trot[2]   # LF-RH, RF-LH
    pace = GetGait("pace").phase_offsets
    assert pace[0] == pace[2] and pace[1] == pace[3]   # left side, right side
    bound = GetGait("bound").phase_offsets
    assert bound[0] == bound[1] and bound[2] == bound[3]  # front, hind


def test_phase_lags():
    np.testing.assert_allclose(GetGait("walk").phase_lags_deg(),
                               [0, 180, 90, 270])
    np.testing.assert_allclose(GetGait("jump").phase_lags_deg(),
                               [0, 0, 270, 270])


def test_bad_gait():
    with pytest.raises(ValueError, match="Unknown gait 'gallop'"):
        GetGait("gallop")
    with pytest.raises(ValueError, match="phase_offsets"):
        Gait("bad", (0.0, 0.5))
