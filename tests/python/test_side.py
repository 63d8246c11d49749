"""The leg (side) of one-leg results, as the command line's --side: calibrate -> angles -> gait."""

import warnings

import pytest

import kneeimu
from conftest import load_json, read_angles_csv, run_cli


@pytest.fixture(scope="module")
def left_trial(sim_trial, tmp_path_factory):
    """The command line's files of the simulated trial with --side left."""
    d = tmp_path_factory.mktemp("left")
    run_cli("calibrate", "--thigh", sim_trial / "cal_thigh.txt", "--shank", sim_trial / "cal_shank.txt", "--side", "left",
            "-o", d / "calibration.json")
    run_cli("gait", "--angles", sim_trial / "angles.csv", "--side", "left", "-o", d / "gait.json")
    return d


def test_calibration_records_the_side_as_the_command_line(sim_trial, left_trial, tmp_path):
    cal = kneeimu.calibrate(str(sim_trial / "cal_thigh.txt"), str(sim_trial / "cal_shank.txt"), side="left")
    assert cal.side == "left"
    cal.save(tmp_path / "calibration.json")
    assert (tmp_path / "calibration.json").read_bytes() == (left_trial / "calibration.json").read_bytes()
    assert kneeimu.Calibration.load(left_trial / "calibration.json").side == "left"
    assert kneeimu.Calibration.load(sim_trial / "calibration.json").side is None  # calibrated without --side
    cal.side = None
    cal.save(tmp_path / "unknown.json")
    assert (tmp_path / "unknown.json").read_bytes() == (sim_trial / "calibration.json").read_bytes()


def test_gait_records_the_side_as_the_command_line(sim_trial, left_trial):
    c = read_angles_csv(sim_trial / "angles.csv")
    cols = (c["time_s"], c["knee_flexion_deg"], c["shank_rate_deg_s"], c["flags"])
    g = kneeimu.gait(*cols, source=str(sim_trial / "angles.csv"), side="left")
    assert g["side"] == "left"
    assert g == load_json(left_trial / "gait.json")
    assert g._strides_csv == (left_trial / "gait_strides.csv").read_text()
    # Without a side it is unknown, as `kneeimu gait` without --side.
    assert kneeimu.gait(*cols)["side"] is None
    assert load_json(sim_trial / "gait.json")["side"] is None


def test_gait_of_angles_takes_the_calibrations_side(sim_trial, left_trial):
    a = kneeimu.angles(left_trial / "calibration.json", str(sim_trial / "walk_thigh.txt"), str(sim_trial / "walk_shank.txt"))
    assert a.side == "left"
    assert kneeimu.gait(a)["side"] == "left"
    assert kneeimu.gait(a, side="right")["side"] == "right"  # given: it wins
    a.side = None
    assert kneeimu.gait(a)["side"] is None


def test_side_overrides_the_calibrations_with_a_warning(sim_trial, left_trial):
    with pytest.warns(UserWarning, match="overrides the side"):
        a = kneeimu.angles(left_trial / "calibration.json", str(sim_trial / "walk_thigh.txt"),
                           str(sim_trial / "walk_shank.txt"), side="right")
    assert a.side == "right"
    assert kneeimu.gait(a)["side"] == "right"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        unknown = kneeimu.angles(sim_trial / "calibration.json", str(sim_trial / "walk_thigh.txt"),
                                 str(sim_trial / "walk_shank.txt"), side="left")
    assert unknown.side == "left"


def test_bad_side_raises(sim_trial):
    with pytest.raises(kneeimu.Error, match="'Left' is not allowed: use one of left, right"):
        kneeimu.calibrate(str(sim_trial / "cal_thigh.txt"), str(sim_trial / "cal_shank.txt"), side="Left")
    cal = kneeimu.Calibration.load(sim_trial / "calibration.json")
    with pytest.raises(kneeimu.Error, match="side"):
        cal.side = "middle"
    a = kneeimu.angles(cal, str(sim_trial / "walk_thigh.txt"), str(sim_trial / "walk_shank.txt"))
    with pytest.raises(kneeimu.Error, match="not with right"):
        kneeimu.gait(a, side="left", right=a)
    assert kneeimu.gait(a, right=a)["side"] == "left"  # two legs: left and right, as --angles-right
