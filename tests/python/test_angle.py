"""KneeAngleEstimator and angles(): the command line's angles.csv and .mot, live = batch, memory."""

import numpy as np
import pytest

import kneeimu
from conftest import read_angles_csv

COLUMNS = ("knee_flexion_deg", "gyr_only_deg", "acc_only_deg")


def assert_equals_angles_csv(a, csv_path):
    """Each value, rounded as angles.csv writes it (4 decimals; rate 3), within 1e-9 of the file's."""
    ref = read_angles_csv(csv_path)
    assert len(a) == len(ref["time_s"])
    np.testing.assert_array_equal(a.flags, ref["flags"].astype(np.uint8))
    for name, digits in (("time_s", 4), *((c, 4) for c in COLUMNS), ("shank_rate_deg_s", 3)):
        mine = np.array([float(f"{x:.{digits}f}") if np.isfinite(x) else np.nan for x in getattr(a, name)])
        np.testing.assert_array_equal(np.isnan(mine), np.isnan(ref[name]), err_msg=name)
        ok = np.isfinite(mine)
        assert np.max(np.abs(mine[ok] - ref[name][ok]), initial=0.0) < 1e-9, name


def read_mot(path):
    lines = path.read_text().splitlines()
    start = lines.index("endheader") + 2
    return np.array([[float(x) for x in line.split("\t")] for line in lines[start:] if line.strip()])


def test_angles_equal_the_command_lines_files(sim_trial):
    a = kneeimu.angles(str(sim_trial / "calibration.json"), str(sim_trial / "walk_thigh.txt"),
                       str(sim_trial / "walk_shank.txt"))
    assert_equals_angles_csv(a, sim_trial / "angles.csv")
    mot = read_mot(sim_trial / "angles.mot")  # 8 decimals, flexion negative
    assert np.max(np.abs(-mot[:, 1] - a.knee_flexion_deg)) < 5e-9 + 1e-9
    np.testing.assert_allclose(a.knee_flexion_deg, np.degrees(a.fused_rad), rtol=1e-15)


def test_angles_follow_the_truth():
    cal_sim = kneeimu.simulate("calibration", duration_s=20, mounting="random")
    walk = kneeimu.simulate("walking", duration_s=30, mounting="random")
    cal = kneeimu.calibrate(cal_sim.thigh, cal_sim.shank)
    a = kneeimu.angles(cal, walk.thigh, walk.shank)
    err = np.degrees(a.fused_rad - walk.truth.knee_flexion_rad[: len(a)])
    assert np.sqrt(np.mean(err[200:] ** 2)) < 1.0


def _walk_and_cal():
    cal_sim = kneeimu.simulate("calibration", duration_s=20)
    walk = kneeimu.simulate("walking", duration_s=20, packet_loss=0.01)
    return kneeimu.calibrate(cal_sim.thigh, cal_sim.shank), kneeimu.align(walk.thigh, walk.shank)[0]


def test_live_estimator_equals_the_batch_call():
    cal, seg = _walk_and_cal()
    batch = kneeimu.angles(cal, seg)
    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz)
    ta, tg, sa, sg, fl = seg.thigh_acc_m_s2, seg.thigh_gyr_rad_s, seg.shank_acc_m_s2, seg.shank_gyr_rad_s, seg.flags
    live = [est.update(ta[k], tg[k], sa[k], sg[k], int(fl[k])) for k in range(len(seg))]
    np.testing.assert_array_equal([s.fused_rad for s in live], batch.fused_rad)
    np.testing.assert_array_equal([s.gyr_rad for s in live], batch.gyr_rad)
    np.testing.assert_array_equal([s.acc_rad for s in live], batch.acc_rad)
    np.testing.assert_array_equal([s.shank_rate_rad_s for s in live], batch.shank_rate_rad_s)
    np.testing.assert_array_equal([s.flags for s in live], batch.flags)
    assert est.state.samples == len(seg)
    # Lists work as 3-vectors too, and estimate() on arrays and on the segment give the same.
    est.reset()
    first = est.update(list(ta[0]), tuple(tg[0]), list(sa[0]), list(sg[0]))
    assert first.fused_rad == batch.fused_rad[0]
    est.reset()  # strided and float32 rows: read in place / converted, the same numbers
    strided = np.asfortranarray(ta)[0]
    assert strided.strides[0] > 8
    again = est.update(strided, tg[0], sa[0], sg[0])
    assert again.fused_rad == batch.fused_rad[0]
    est.reset()
    f32 = est.update(ta[0].astype(np.float32), tg[0], sa[0], sg[0])
    assert abs(f32.fused_rad - batch.fused_rad[0]) < 1e-5
    est.reset()
    from_arrays = est.estimate(ta, tg, sa, sg, fl, t0_s=seg.t0_s)
    est.reset()
    from_segment = est.estimate(seg)
    np.testing.assert_array_equal(from_arrays.fused_rad, batch.fused_rad)
    np.testing.assert_array_equal(from_segment.fused_rad, batch.fused_rad)
    np.testing.assert_allclose(from_arrays.time_s, batch.time_s, atol=1e-12)


def test_estimate_continues_the_state():
    cal, seg = _walk_and_cal()
    whole = kneeimu.KneeAngleEstimator(cal, seg.rate_hz).estimate(seg)
    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz)
    arrays = (seg.thigh_acc_m_s2, seg.thigh_gyr_rad_s, seg.shank_acc_m_s2, seg.shank_gyr_rad_s)
    h = len(seg) // 2
    a = est.estimate(*(x[:h] for x in arrays), seg.flags[:h])
    b = est.estimate(*(x[h:] for x in arrays), seg.flags[h:])
    np.testing.assert_array_equal(np.concatenate([a.fused_rad, b.fused_rad]), whole.fused_rad)


def test_angle_results_are_views():
    cal, seg = _walk_and_cal()
    a = kneeimu.angles(cal, seg)
    # Fields of the C++ samples in place (a strided view, no copy), kept alive by the array.
    assert a.fused_rad.strides[0] > 8 and a.fused_rad.base is not None and not a.fused_rad.flags.writeable


def test_params_are_keywords_with_the_cpp_defaults():
    cal, seg = _walk_and_cal()
    p = kneeimu.KneeAngleParams()
    assert (p.fusion_time_constant_s, p.estimate_bias, p.bias_time_constant_s) == (0.5, True, 4.0)
    slow = kneeimu.angles(cal, seg, fusion_time_constant_s=2.0)
    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz, fusion_time_constant_s=2.0)
    assert est.params.fusion_time_constant_s == 2.0
    np.testing.assert_array_equal(est.estimate(seg).fused_rad, slow.fused_rad)
    assert not np.array_equal(slow.fused_rad, kneeimu.angles(cal, seg).fused_rad)
    with pytest.raises(TypeError, match="tau"):
        kneeimu.KneeAngleEstimator(cal, 100.0, tau=1.0)


def test_bad_input_raises():
    cal, seg = _walk_and_cal()
    est = kneeimu.KneeAngleEstimator(cal, 100.0)
    with pytest.raises(kneeimu.Error, match="thigh_acc_m_s2"):
        est.update([0.0, 9.81], [0, 0, 0], [0, 0, 9.81], [0, 0, 0])
    with pytest.raises(kneeimu.Error, match="shank_gyr_rad_s"):
        est.update([0, 0, 9.81], [0, 0, 0], [0, 0, 9.81], ["a", 0, 0])
    with pytest.raises(kneeimu.Error, match="rows"):
        est.estimate(np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(kneeimu.Error, match="shape"):
        est.estimate(np.zeros((5, 4)), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)))


def test_calibration_of_other_sensors_is_refused():
    cal_sim = kneeimu.simulate("calibration", duration_s=20)
    walk = kneeimu.simulate("walking", duration_s=10)

    def named(rec, dev):
        return kneeimu.Recording(rec.acc_m_s2, rec.gyr_rad_s, rec.rate_hz, counter=rec.counter, device_id=dev)

    cal = kneeimu.calibrate(named(cal_sim.thigh, "00B40001"), named(cal_sim.shank, "00B40002"))
    thigh, shank = named(walk.thigh, "00B40003"), named(walk.shank, "00B40002")
    with pytest.raises(kneeimu.Error, match="00B40003"):
        kneeimu.angles(cal, thigh, shank)
    assert len(kneeimu.angles(cal, thigh, shank, force=True)) == 1000


def _rss_kib():
    with open("/proc/self/statm") as f:
        import os

        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def test_no_memory_growth_over_a_million_updates():
    cal, seg = _walk_and_cal()
    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz)
    n = len(seg)
    ta, tg, sa, sg = (list(map(tuple, x)) for x in (seg.thigh_acc_m_s2, seg.thigh_gyr_rad_s, seg.shank_acc_m_s2,
                                                     seg.shank_gyr_rad_s))
    update = est.update
    for k in range(100_000):  # warm up: every cache and free list filled
        update(ta[k % n], tg[k % n], sa[k % n], sg[k % n])
    before = _rss_kib()
    for k in range(1_000_000):
        i = k % n
        update(ta[i], tg[i], sa[i], sg[i])
    grown = _rss_kib() - before
    assert est.state.samples == 1_100_000
    assert grown < 1024, f"RSS grew {grown} KiB over 10^6 update() calls"  # a leak of 8 bytes/call is 7.8 MiB


def test_real_walk_live_estimator_equals_the_batch_call(real_trial):
    d, thigh, shank = real_trial
    cal = kneeimu.Calibration.load(d / "calibration.json")
    seg = kneeimu.align(kneeimu.read(str(thigh)), kneeimu.read(str(shank)))[0]
    batch = kneeimu.angles(cal, seg)
    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz)
    ta, tg, sa, sg, fl = seg.thigh_acc_m_s2, seg.thigh_gyr_rad_s, seg.shank_acc_m_s2, seg.shank_gyr_rad_s, seg.flags
    live = np.array([est.update(ta[k], tg[k], sa[k], sg[k], int(fl[k])).fused_rad for k in range(len(seg))])
    np.testing.assert_array_equal(live, batch.fused_rad)
