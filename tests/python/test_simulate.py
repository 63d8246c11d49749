"""simulate(): the command line's files, the truth, bad settings; the tables (pandas optional)."""

import re
from pathlib import Path

import numpy as np
import pytest

import kneeimu
from conftest import run_cli

DOCS = Path(__file__).resolve().parents[2] / "docs" / "python.md"


@pytest.mark.parametrize("cli_args,kwargs", [
    (["--motion", "calibration", "--duration", "8", "--mounting", "random", "--mounting-seed", "5"],
     dict(motion="calibration", duration_s=8, mounting="random", mounting_seed=5)),
    (["--motion", "stairs", "--duration", "12", "--side", "right", "--realistic", "--noise-seed", "3"],
     dict(motion="stairs", duration_s=12, side="right", realistic=True, noise_seed=3)),
    (["--motion", "sit-to-stand", "--duration", "10", "--rate", "60", "--packet-loss", "0.05"],
     dict(motion="sit_to_stand", duration_s=10, rate_hz=60, packet_loss=0.05)),
])
def test_simulation_equals_the_command_lines_files(tmp_path, cli_args, kwargs):
    run_cli("simulate", *cli_args, "-o", tmp_path / "cli")
    sim = kneeimu.simulate(**kwargs)
    sim.save(str(tmp_path / "py"))
    for suffix in ("_thigh.txt", "_shank.txt", "_truth.csv", "_truth.json"):
        assert (tmp_path / f"py{suffix}").read_bytes() == (tmp_path / f"cli{suffix}").read_bytes(), suffix


def test_truth_and_recordings():
    sim = kneeimu.simulate("walking", duration_s=10, rate_hz=50)
    assert len(sim.thigh) == len(sim.shank) == 500
    assert sim.truth.time_s.shape == sim.truth.knee_flexion_rad.shape == (500,)
    assert abs(np.linalg.norm(sim.truth.j_thigh) - 1) < 1e-12
    assert len(sim.truth.heel_strike_s) >= 5
    assert sim.truth.config.motion == "walking" and sim.truth.config.rate_hz == 50
    assert np.degrees(sim.truth.knee_flexion_rad).max() > 50


def test_bad_settings_raise():
    with pytest.raises(kneeimu.Error, match="motion"):
        kneeimu.simulate("dancing")
    with pytest.raises(kneeimu.Error, match="1e7|samples"):
        kneeimu.simulate(duration_s=86400, rate_hz=2000)
    with pytest.raises(kneeimu.Error, match="rate_hz"):
        kneeimu.simulate(rate_hz=0)
    with pytest.raises(TypeError, match="seed"):
        kneeimu.simulate(seed=1)


def test_tables():
    pd = pytest.importorskip("pandas")
    sim = kneeimu.simulate("walking", duration_s=20)
    cal_sim = kneeimu.simulate("calibration", duration_s=20)
    rec = sim.thigh.to_dataframe()
    assert list(rec.columns[:4]) == ["counter", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"]
    np.testing.assert_array_equal(rec["gyr_z_rad_s"], sim.thigh.gyr_rad_s[:, 2])
    seg = kneeimu.align(sim.thigh, sim.shank)[0]
    assert len(seg.to_dataframe()) == len(seg)
    a = kneeimu.angles(kneeimu.calibrate(cal_sim.thigh, cal_sim.shank), seg)
    df = a.to_dataframe()
    assert list(df.columns) == ["time_s", "knee_flexion_deg", "gyr_only_deg", "acc_only_deg", "shank_rate_deg_s",
                                "flags"]
    np.testing.assert_array_equal(df["knee_flexion_deg"], a.knee_flexion_deg)
    g = kneeimu.gait(a)
    strides = g.to_dataframe()
    assert isinstance(strides, pd.DataFrame) and len(strides) == g["stride_count"]
    assert "peak_swing_flexion_deg" in strides.columns
    assert set(g.events_dataframe()["type"]) == {"toe_off", "mid_swing", "heel_strike"}


def test_the_documented_example_runs_as_written(tmp_path, monkeypatch):
    pytest.importorskip("pandas")
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    block = re.search(r"```python\n(.*?)```", DOCS.read_text(), re.S).group(1)
    assert len(block.strip().splitlines()) <= 10
    for motion, prefix in (("calibration", "cal"), ("walking", "walk")):
        run_cli("simulate", "--motion", motion, "--duration", "20" if motion == "calibration" else "30", "--mounting",
                "random", "-o", tmp_path / prefix)
    monkeypatch.chdir(tmp_path)
    exec(compile(block, str(DOCS), "exec"), {})
    assert (tmp_path / "cycle.png").stat().st_size > 1000
