"""gait(): gait.json's keys and values as `kneeimu gait` writes them, both sides, bad input."""

import numpy as np
import pytest

import kneeimu
from conftest import load_json, read_angles_csv, run_cli


def gait_of_csv(path, **kw):
    c = read_angles_csv(path)
    return kneeimu.gait(c["time_s"], c["knee_flexion_deg"], c["shank_rate_deg_s"], c["flags"], source=str(path), **kw)


def test_gait_equals_the_command_lines_file(sim_trial, tmp_path):
    g = gait_of_csv(sim_trial / "angles.csv")
    ref = load_json(sim_trial / "gait.json")
    assert list(g.keys()) == list(ref.keys())
    assert g == ref
    assert g["stride_count"] >= 20
    g.save(tmp_path / "gait.json")
    assert (tmp_path / "gait.json").read_bytes() == (sim_trial / "gait.json").read_bytes()
    assert (tmp_path / "gait_strides.csv").read_bytes() == (sim_trial / "gait_strides.csv").read_bytes()


def test_gait_of_angles_finds_the_simulated_strides():
    cal_sim = kneeimu.simulate("calibration", duration_s=20)
    walk = kneeimu.simulate("walking", duration_s=30)
    a = kneeimu.angles(kneeimu.calibrate(cal_sim.thigh, cal_sim.shank), walk.thigh, walk.shank)
    g = kneeimu.gait(a)
    hs = [e["time_s"] for e in g["events"] if e["type"] == "heel_strike"]
    truth = walk.truth.heel_strike_s
    assert len(hs) >= 20
    # Every true initial contact found within 50 ms (the detector also reports the start ramp's first step).
    assert all(np.min(np.abs(np.array(hs) - t)) < 0.05 for t in truth)
    assert len(g["mean_curve_deg"]) == 101 and len(g["cycle_percent"]) == 101


def test_both_sides_and_parameters_as_the_command_line(sim_trial, tmp_path):
    run_cli("gait", "--angles", sim_trial / "angles.csv", "--angles-right", sim_trial / "angles.csv", "--min-swing-peak",
            "60", "--heel-strike", "first-minimum", "--polarity", "positive", "-o", tmp_path / "both.json")
    c = read_angles_csv(sim_trial / "angles.csv")
    cols = (c["time_s"], c["knee_flexion_deg"], c["shank_rate_deg_s"], c["flags"])
    g = kneeimu.gait(*cols, source=str(sim_trial / "angles.csv"), right=cols, right_source=str(sim_trial / "angles.csv"),
                     min_swing_peak_deg_s=60.0, heel_strike_rule="first_minimum", polarity="positive")
    assert g == load_json(tmp_path / "both.json")
    assert g["symmetry_index_percent"]["stride_time"] == 0.0
    assert g["parameters"]["heel_strike_rule"] == "first_minimum"


def test_split_tracks_as_angles_csv_is_read(sim_trial, tmp_path):
    c = read_angles_csv(sim_trial / "angles.csv")
    keep = (c["time_s"] < 12) | (c["time_s"] > 14)  # a gap: two tracks
    lines = (sim_trial / "angles.csv").read_text().splitlines()
    (tmp_path / "gap.csv").write_text("\n".join([lines[0]] + [l for l, k in zip(lines[1:], keep) if k]) + "\n")
    run_cli("gait", "--angles", tmp_path / "gap.csv", "-o", tmp_path / "gap.json")
    assert gait_of_csv(tmp_path / "gap.csv") == load_json(tmp_path / "gap.json")


def test_bad_input_raises():
    t = np.arange(1000) / 100.0
    z = np.zeros(1000)
    with pytest.raises(kneeimu.Error, match="does not increase"):
        kneeimu.gait(t[::-1], z, z)
    with pytest.raises(kneeimu.Error, match="at least 2"):
        kneeimu.gait(t[:1], z[:1], z[:1])
    bad = z.copy()
    bad[5] = np.nan
    with pytest.raises(kneeimu.Error, match="knee_flexion_deg.*not finite"):
        kneeimu.gait(t, bad, z)
    with pytest.raises(kneeimu.Error, match="values, expected"):
        kneeimu.gait(t, z[:10], z)
    with pytest.raises(kneeimu.Error, match="min_stride_s"):
        kneeimu.gait(t, z, z, min_stride_s=3.0, max_stride_s=2.0)
    with pytest.raises(kneeimu.Error, match="polarity"):
        kneeimu.gait(t, z, z, polarity="sideways")
    with pytest.raises(TypeError, match="min_swing_peak"):
        kneeimu.gait(t, z, z, min_swing_peak=40.0)  # units in the names: min_swing_peak_deg_s
    g = kneeimu.gait(t, z, z)  # no walking: an empty analysis, not an error
    assert g["stride_count"] == 0


def test_real_walk_gait_equals_the_command_lines_file(real_trial):
    d, thigh, shank = real_trial
    assert gait_of_csv(d / "angles.csv") == load_json(d / "gait.json")
    from test_angle import assert_equals_angles_csv

    a = kneeimu.angles(kneeimu.Calibration.load(d / "calibration.json"), str(thigh), str(shank))
    assert_equals_angles_csv(a, d / "angles.csv")
    assert kneeimu.gait(a)["stride_count"] > 5
