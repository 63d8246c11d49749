"""read(), read_all(), info(), align(): against the simulator, the command line and ../shared."""

import json

import numpy as np
import pytest

import kneeimu
from conftest import SHARED, run_cli, shared


def test_read_equals_the_simulated_recording(sim_trial):
    sim = kneeimu.simulate("walking", duration_s=30, mounting="random")
    for seg in ("thigh", "shank"):
        rec = kneeimu.read(sim_trial / f"walk_{seg}.txt")
        truth = getattr(sim, seg)
        assert rec.rate_hz == pytest.approx(100.0)
        assert len(rec) == len(truth) == 3000
        np.testing.assert_array_equal(rec.counter, truth.counter)
        # The file holds 9 significant digits.
        np.testing.assert_allclose(rec.acc_m_s2, truth.acc_m_s2, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(rec.gyr_rad_s, truth.gyr_rad_s, rtol=1e-8, atol=1e-12)
        assert rec.source == str(sim_trial / f"walk_{seg}.txt")
        assert rec.line[0] > 1  # 1-based line numbers after the header


def test_arrays_are_read_only_views_of_the_recording():
    rec = kneeimu.simulate("walking", duration_s=2).thigh
    a, b = rec.acc_m_s2, rec.acc_m_s2
    assert a.shape == (200, 3) and a.dtype == np.float64
    assert np.shares_memory(a, b)  # no copy: both view the recording's own samples
    assert not a.flags.writeable
    del rec
    assert np.isfinite(a).all()  # the view keeps the recording alive


def test_recording_from_arrays_marks_impossible_values_bad():
    acc = np.tile([0.0, 0.0, 9.81], (10, 1))
    acc[3, 1] = 1e6  # beyond any accelerometer's range
    rec = kneeimu.Recording(acc, np.zeros((10, 3)), 100.0, device_id="ABC")
    assert rec.device_id == "ABC" and len(rec) == 10
    assert np.isnan(rec.acc_m_s2[3, 1]) and np.isfinite(rec.acc_m_s2[2]).all()
    np.testing.assert_array_equal(rec.counter, np.arange(10))


@pytest.mark.parametrize("rate_hz", [0.5, 20000.0, float("nan")])
def test_recording_refuses_a_rate_the_readers_refuse(rate_hz):
    # The readers' range (1..10000 Hz), not the 0..100000 Hz this once took.
    with pytest.raises(kneeimu.Error, match="rate_hz"):
        kneeimu.Recording(np.zeros((10, 3)), np.zeros((10, 3)), rate_hz)


@pytest.mark.parametrize("bad", [np.zeros((10, 2)), np.zeros(10), "text"])
def test_recording_refuses_arrays_of_the_wrong_shape(bad):
    with pytest.raises(kneeimu.Error, match="acc_m_s2"):
        kneeimu.Recording(bad, np.zeros((10, 3)), 100.0)


def test_read_errors_name_the_file(tmp_path):
    with pytest.raises(kneeimu.Error) as e:
        kneeimu.read(tmp_path / "missing.txt")
    assert isinstance(e.value, ValueError)
    assert str(tmp_path / "missing.txt") in str(e.value)
    assert e.value.where.startswith(str(tmp_path / "missing.txt"))
    bad = tmp_path / "bad.txt"
    bad.write_text("// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\n1\t2\n")
    # `kneeimu info` describes such a file (issue 15.3) and names what is missing; reading it is an error
    # carrying the same reason.
    code, out, _ = run_cli("info", bad)
    assert "NOT readable for angles" in out and "no gyroscope columns (Gyr_X, Gyr_Y, Gyr_Z)" in out
    with pytest.raises(kneeimu.Error) as e:
        kneeimu.read(bad)
    assert str(e.value).startswith(str(bad) + ": no gyroscope columns (Gyr_X, Gyr_Y, Gyr_Z)")
    with pytest.raises(kneeimu.Error, match="format"):
        kneeimu.read(bad, format="no-such-format")


def test_align_flags_lost_packets_and_refuses_long_gaps():
    sim = kneeimu.simulate("walking", duration_s=20, packet_loss=0.02)
    segs = kneeimu.align(sim.thigh, sim.shank)
    assert len(segs) == 1
    seg = segs[0]
    assert len(seg) == len(seg.time_s) == seg.thigh_acc_m_s2.shape[0]
    lost = (seg.flags & kneeimu.FLAG_LOST_PACKET) != 0
    assert 0.02 < lost.mean() < 0.06  # either sensor's losses
    assert np.isfinite(seg.thigh_gyr_rad_s).all() and np.isfinite(seg.shank_acc_m_s2).all()
    np.testing.assert_allclose(np.diff(seg.time_s), 0.01)
    acc = sim.thigh.acc_m_s2.copy()
    acc[500:600] = np.nan  # a 1 s hole
    holey = kneeimu.Recording(acc, sim.thigh.gyr_rad_s, 100.0, counter=sim.thigh.counter)
    with pytest.raises(kneeimu.Error, match="gap|bad|lost"):
        kneeimu.align(holey, sim.shank)
    assert len(kneeimu.align(holey, sim.shank, split=True)) == 2


def test_counters_of_different_kinds_are_paired_from_their_first_rows():
    sim = kneeimu.simulate("walking", duration_s=10)
    assert sim.thigh.counter_origin == "packet_counter"
    assert sim.thigh.counter[0] > 60000  # the simulator starts near the 16-bit wrap
    rows = kneeimu.Recording(sim.shank.acc_m_s2, sim.shank.gyr_rad_s, 100.0)
    assert rows.counter_origin == "row_number"
    # A packet counter and row order share no time: the first rows pair (compared, the counter's
    # 65000 had shifted the shank by the wrap's remainder).
    seg = kneeimu.align(sim.thigh, rows)[0]
    assert len(seg) == len(sim.thigh)
    np.testing.assert_array_equal(seg.shank_gyr_rad_s[:5], sim.shank.gyr_rad_s[:5])


def test_align_refuses_one_sensor_twice():
    sim = kneeimu.simulate("walking", duration_s=5)
    with pytest.raises(kneeimu.Error):
        kneeimu.align(sim.thigh, sim.thigh)


def _cli_info(path):
    _, out, _ = run_cli("info", "--json", path)
    return json.loads(out)["files"][0]


@pytest.mark.parametrize("rel", [
    "data/neura-walk-left/S02-Trial-Walk-1-000_00B40C45.txt",
    "data/xsens-formats/MT46_01-000_00B42D4D.txt",
    "data/xsens-formats/trial031/MT_012005D6_031-000_00B421AF.txt",
    "data/xsens-formats/trial031/MT_012005D6_031.mtb",
    "data/apdm/apdm_format7.csv",
    "data/apdm/imuData01.csv",
])
def test_every_shared_format_reads_as_the_command_line_sees_it(cli, rel):
    path = shared(rel)
    ref = _cli_info(path)
    assert kneeimu.info(path) == ref  # every field of `kneeimu info --json`
    readable = [d for d in ref["devices"] if d["readable"]]
    if not readable:  # an Awinda snapshot .mtb: reported, not converted
        with pytest.raises(kneeimu.Error, match="export text"):
            kneeimu.read_all(path)
        return
    recs = kneeimu.read_all(path)
    assert len(recs) == len(readable)
    for rec, d in zip(recs, readable):
        assert len(rec) == d["samples"]
        assert rec.rate_hz == pytest.approx(d["rate_hz"])
        assert rec.device_id == d["device_id"]
        assert rec.acc_m_s2.shape == (d["samples"], 3)
    one = kneeimu.read(path, device=recs[-1].device_id) if len(recs) > 1 else kneeimu.read(path)
    np.testing.assert_array_equal(one.gyr_rad_s, recs[-1].gyr_rad_s)


def test_a_file_without_rate_needs_rate_hz():
    path = shared("data/xsens-formats/MT2022_ACC_GYRO_ROT_ALL_TAB_NAN_00B42D4B.txt")
    with pytest.raises(kneeimu.Error, match="rate"):
        kneeimu.read(path)
    rec = kneeimu.read(path, rate_hz=100.0)
    assert rec.rate_hz == 100.0 and np.isnan(rec.acc_m_s2).any()  # its NaN fields stay NaN


def test_multi_device_file_needs_a_device():
    path = shared("data/apdm/apdm_format7.csv")
    assert len(kneeimu.read_all(path)) >= 2
    with pytest.raises(kneeimu.Error, match="5718"):
        kneeimu.read(path)  # the error lists the devices found
    assert kneeimu.read(path, device="Lumbar").device_id == "5718"


def test_real_walk_aligns():
    segs = kneeimu.align(kneeimu.read(shared("data/neura-walk-left/S02-Trial-Walk-1-000_00B40C45.txt")),
                         kneeimu.read(shared("data/neura-walk-left/S02-Trial-Walk-1-000_00B40C44.txt")))
    assert len(segs) == 1 and len(segs[0]) > 1000
    assert segs[0].thigh_sensor.device_id.upper() == "00B40C45"
    assert SHARED.exists()
