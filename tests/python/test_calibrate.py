"""calibrate(), Calibration.save/load: the command line's calibration.json, its refusals, force."""

import numpy as np
import pytest

import kneeimu
from conftest import load_json, run_cli


def test_calibration_equals_the_command_lines_file(sim_trial, tmp_path):
    cal = kneeimu.calibrate(str(sim_trial / "cal_thigh.txt"), str(sim_trial / "cal_shank.txt"))
    cal.save(tmp_path / "calibration.json")
    assert (tmp_path / "calibration.json").read_bytes() == (sim_trial / "calibration.json").read_bytes()
    # From Recordings: the same.
    recs = [kneeimu.read(str(sim_trial / f"cal_{s}.txt")) for s in ("thigh", "shank")]
    again = kneeimu.calibrate(*recs)
    np.testing.assert_array_equal(again.j_thigh, cal.j_thigh)
    assert again.quality.verdict == "good" and again.quality.problems == []


def test_calibration_finds_the_simulated_axes():
    sim = kneeimu.simulate("calibration", duration_s=20, mounting="random", mounting_seed=7)
    cal = kneeimu.calibrate(sim.thigh, sim.shank)
    for est, truth in ((cal.j_thigh, sim.truth.j_thigh), (cal.j_shank, sim.truth.j_shank)):
        assert np.degrees(np.arccos(np.clip(est @ truth, -1, 1))) < 0.5
    assert cal.quality.axis_method in ("hinge", "level")
    assert cal.quality.j_thigh_sd_deg < 3.0
    assert cal.quality.thigh_gyr_bias_rad_s.shape == (3,)


def test_load_gives_the_saved_fields(sim_trial):
    cal = kneeimu.Calibration.load(sim_trial / "calibration.json")
    doc = load_json(sim_trial / "calibration.json")
    assert cal.quality.verdict == "good"
    assert cal.sources == [str(sim_trial / "cal_thigh.txt"), str(sim_trial / "cal_shank.txt")]
    assert cal.rate_hz == pytest.approx(100.0)
    assert abs(np.linalg.norm(cal.j_thigh) - 1) < 1e-9
    assert doc  # a JSON object


def test_rigid_knee_is_refused_as_by_the_command_line(tmp_path):
    sim = kneeimu.simulate("calibration", duration_s=20, knee_motion_scale=0.0)
    sim.save(str(tmp_path / "rigid"))
    code, _, err = run_cli("calibrate", "--thigh", tmp_path / "rigid_thigh.txt", "--shank",
                           tmp_path / "rigid_shank.txt", "-o", tmp_path / "cli.json", ok=False)
    assert code == 1
    with pytest.raises(kneeimu.Error) as e:
        kneeimu.calibrate(str(tmp_path / "rigid_thigh.txt"), str(tmp_path / "rigid_shank.txt"))
    assert err.strip() == f"kneeimu: error: {e.value}"
    # force: kept, marked poor with the reasons, as `--force` writes it.
    run_cli("calibrate", "--force", "--thigh", tmp_path / "rigid_thigh.txt", "--shank", tmp_path / "rigid_shank.txt",
            "-o", tmp_path / "cli.json")
    cal = kneeimu.calibrate(str(tmp_path / "rigid_thigh.txt"), str(tmp_path / "rigid_shank.txt"), force=True)
    assert cal.quality.verdict == "poor" and cal.quality.problems
    cal.save(tmp_path / "py.json")
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()


def test_options_are_keywords_with_the_cpp_defaults(sim_trial):
    o = kneeimu.CalibrationOptions()
    assert (o.max_axis_sd_deg, o.min_motion_s, o.method, o.force, o.zero_s) == (3.0, 3.0, "auto", False, None)
    recs = [kneeimu.read(str(sim_trial / f"cal_{s}.txt")) for s in ("thigh", "shank")]
    hinge = kneeimu.calibrate(*recs, method="hinge", zero_s=(0.2, 1.8))
    assert hinge.quality.axis_method == "hinge"
    assert hinge.quality.zero_start_s == pytest.approx(0.2, abs=0.011)
    with pytest.raises(kneeimu.Error, match="method"):
        kneeimu.calibrate(*recs, method="magic")
    with pytest.raises(TypeError, match="no_such_option"):
        kneeimu.calibrate(*recs, no_such_option=1)
    with pytest.raises(kneeimu.Error, match="too short|motion|still|samples"):
        kneeimu.calibrate(*recs, min_motion_s=1000.0)


def test_calibration_json_errors_name_the_file(tmp_path):
    p = tmp_path / "calibration.json"
    p.write_text('{"j_thigh": [1, 0]}')
    with pytest.raises(kneeimu.Error) as e:
        kneeimu.Calibration.load(p)
    assert str(p) in str(e.value)
    with pytest.raises(kneeimu.Error):
        kneeimu.Calibration.load(tmp_path / "absent.json")


def test_real_walk_calibration_equals_the_command_lines_file(real_trial, tmp_path):
    d, thigh, shank = real_trial
    cal = kneeimu.calibrate(str(thigh), str(shank))
    cal.save(tmp_path / "calibration.json")
    assert (tmp_path / "calibration.json").read_bytes() == (d / "calibration.json").read_bytes()
    assert cal.quality.axis_method == "level"  # the plain hinge fit is not anatomical on this walk
