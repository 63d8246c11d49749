"""kneeimu: the knee flexion angle from two IMUs (thigh, shank) and gait analysis.

The library's stages with NumPy arrays: read -> align -> calibrate -> angle -> gait, and the
simulator. SI units as in the C++ API (m/s^2, rad/s, rad, m, s); degrees only where kneeimu's files
have them (angles.csv's columns, gait.json). Results equal the command line's files.
Reference: docs/python.md.
"""

import json as _json
import os as _os
import warnings as _warnings

import numpy as _np

from . import _kneeimu as _k
from ._kneeimu import (  # noqa: F401  (the public classes)
    Angles,
    Calibration,
    CalibrationOptions,
    CalibrationQuality,
    Error,
    GaitParams,
    KneeAngleParams,
    KneeAngleSample,
    KneeAngleState,
    Recording,
    Segment,
    SensorSource,
    SimConfig,
    SimRealism,
    SimTruth,
    Simulation,
    SitToStandParams,
)

__version__ = "0.1.0"
Error.__module__ = "kneeimu"  # shown as kneeimu.Error in tracebacks

# Per-sample flags (bit mask), as in angles.csv and the C++ SampleFlag.
FLAG_LOST_PACKET = 1  #: a lost packet of either sensor was bridged by interpolation
FLAG_BAD_VALUE = 2  #: a NaN/Inf/blank value of either sensor was bridged by interpolation
FLAG_ACC_UNDEFINED = 4  #: accelerometer angle undefined: the gyroscope alone carried the estimate

__all__ = [
    "read", "read_all", "info", "align", "calibrate", "angles", "KneeAngleEstimator", "gait", "GaitResult",
    "simulate", "Error", "Recording", "Segment", "SensorSource", "Calibration", "CalibrationOptions",
    "CalibrationQuality", "KneeAngleParams", "KneeAngleSample", "KneeAngleState", "Angles", "GaitParams",
    "SitToStandParams", "SimConfig", "SimRealism", "SimTruth", "Simulation",
    "FLAG_LOST_PACKET", "FLAG_BAD_VALUE", "FLAG_ACC_UNDEFINED",
]


def _fill(targets, kwargs, what):
    """Sets each keyword on the first of `targets` (settings objects) that has that field."""
    for name, value in kwargs.items():
        for t in targets:
            if not name.startswith("_") and hasattr(t, name):
                setattr(t, name, value)
                break
        else:
            raise TypeError(f"{what}() got an unexpected keyword argument '{name}'")
    return targets[0]


def _path(p):
    return _os.fspath(p)


# ---- read, align ---------------------------------------------------------------------------

def read(path, *, format=None, rate_hz=0.0, device="", columns="", gyr_unit="", acc_unit="", time_unit=""):
    """One sensor's recording from any file kneeimu reads (format detected from content).

    format: "xsens-text", "xsens-mtb", "movella-dot-csv", "apdm-csv", "apdm-h5", "generic-csv" to
    insist on one; rate_hz for files that do not state it [Hz]; device: id or APDM label in a
    multi-device file; columns/gyr_unit/acc_unit/time_unit: generic CSV mapping and units.
    """
    return _k._read(_path(path), format or "", float(rate_hz), device, columns, gyr_unit, acc_unit, time_unit)


def read_all(path, *, rate_hz=0.0, columns="", gyr_unit="", acc_unit="", time_unit=""):
    """Every device of a file (one for single-sensor formats), as a list of Recording."""
    return _k._read_all(_path(path), float(rate_hz), columns, gyr_unit, acc_unit, time_unit)


def info(path):
    """What a file holds, as `kneeimu info --json` (format, devices, rates, samples, losses)."""
    return _k._info(_path(path))


def align(thigh, shank, *, max_gap_s=0.25, split=False):
    """Thigh and shank recordings on one repaired, flagged grid: a list of Segment.

    Lost packets and bad values up to max_gap_s [s] are interpolated and flagged; a longer gap is
    an Error, or with split=True the end of a segment.
    """
    return _k._align(thigh, shank, float(max_gap_s), bool(split))


def _segments(thigh, shank, max_gap_s, split, rate_hz):
    """Segments and the input names from a Segment, a list of them, Recordings or paths."""
    if isinstance(thigh, Segment):
        if shank is not None:
            raise TypeError("give a Segment alone, or thigh and shank recordings")
        return [thigh], None
    if isinstance(thigh, (list, tuple)) and thigh and all(isinstance(s, Segment) for s in thigh):
        return list(thigh), None
    if shank is None:
        raise TypeError("shank is missing: give thigh and shank (Recording or path), or a Segment")
    names = []
    recs = []
    for r in (thigh, shank):
        if not isinstance(r, Recording):
            r = read(r, rate_hz=rate_hz)
        recs.append(r)
        names.append(r.source)
    return align(recs[0], recs[1], max_gap_s=max_gap_s, split=split), names


# ---- calibrate -----------------------------------------------------------------------------

def calibrate(thigh, shank=None, *, zero_s=None, method="auto", force=False, side=None, max_gap_s=0.25, split=False,
              rate_hz=0.0, sources=None, **options):
    """Hinge axes, joint centre, signs, zero and quality, as `kneeimu calibrate`.

    thigh, shank: Recording or path each, or one Segment (thigh alone). Recordings are aligned
    (max_gap_s, split) and the longest segment is used, as by the command line. zero_s: (start,
    end) of a still straight-leg period [s]; method: "auto" | "hinge" | "level"; force: keep a
    calibration that fails a check, marked "poor", instead of raising kneeimu.Error; side: the leg,
    "left" | "right" | None (unknown), recorded in the Calibration (calibration.json) for angles()
    and gait(), as `kneeimu calibrate --side`. Every other CalibrationOptions field is a keyword
    (e.g. max_axis_sd_deg=3.0).
    """
    side = _k._knee_side(side)  # checked before the fit
    segs, names = _segments(thigh, shank, max_gap_s, split, rate_hz)
    seg = segs[0]
    for s in segs:  # the first longest, as the command line picks it
        if len(s) > len(seg):
            seg = s
    opts = _fill([CalibrationOptions()], options, "calibrate")
    opts.zero_s = None if zero_s is None else (float(zero_s[0]), float(zero_s[1]))
    opts.method = method
    opts.force = bool(force)
    if sources is None:
        sources = names if names is not None else [seg.thigh_sensor.file, seg.shank_sensor.file]
    cal = _k._calibrate(seg, opts, [_path(s) for s in sources])
    cal.side = side
    return cal


# ---- angle ---------------------------------------------------------------------------------

def _params(params, kwargs, what):
    p = KneeAngleParams()
    if params is not None:
        for name in dir(params):
            if not name.startswith("_"):
                setattr(p, name, getattr(params, name))
    return _fill([p], kwargs, what)


class KneeAngleEstimator(_k._KneeAngleEstimator):
    """The live estimator: update() per sample, estimate() for arrays; the same numbers either way.

    KneeAngleEstimator(calibration, rate_hz, params=None, **KneeAngleParams fields), e.g.
    fusion_time_constant_s=0.5. update(thigh_acc_m_s2, thigh_gyr_rad_s, shank_acc_m_s2,
    shank_gyr_rad_s, flags=0) takes 3-vectors (arrays, lists or tuples) and returns a
    KneeAngleSample [rad]; the state carries over between calls of update() and estimate().
    """

    def __init__(self, calibration, rate_hz, params=None, **kwargs):
        super().__init__(calibration, float(rate_hz), _params(params, kwargs, "KneeAngleEstimator"))
        self.rate_hz = float(rate_hz)

    def estimate(self, thigh_acc_m_s2, thigh_gyr_rad_s=None, shank_acc_m_s2=None, shank_gyr_rad_s=None, flags=None,
                 t0_s=0.0):
        """Every sample of a Segment, or of four (n, 3) arrays [m/s^2, rad/s], in order: Angles.

        Continues from the estimator's state (as update() would); times t0_s + k / rate_hz for arrays.
        """
        if isinstance(thigh_acc_m_s2, Segment):
            return self._estimate_segment(thigh_acc_m_s2)
        if shank_gyr_rad_s is None:
            raise TypeError("estimate() needs a Segment or four (n, 3) arrays")
        return self._estimate_arrays(self.rate_hz, thigh_acc_m_s2, thigh_gyr_rad_s, shank_acc_m_s2, shank_gyr_rad_s,
                                     flags, float(t0_s))


def angles(calibration, thigh, shank=None, *, force=False, side=None, max_gap_s=0.25, split=False, rate_hz=0.0,
           params=None, **kwargs):
    """The knee angle of a trial, as `kneeimu angle` writes angles.csv: Angles.

    calibration: Calibration or calibration.json path; thigh, shank: Recording or path each, or a
    Segment or list of Segments (thigh alone). Each segment starts afresh. A calibration made
    with other sensors (device ids) raises kneeimu.Error unless force=True. side: the leg, "left" |
    "right", overriding the calibration's (a warning when they differ), as `kneeimu angle --side`;
    the result's side is it, else the calibration's, and gait() of the result records it.
    KneeAngleParams fields are keywords (fusion_time_constant_s=0.5, ...).
    """
    side = _k._knee_side(side)
    where = "calibration"
    if not isinstance(calibration, Calibration):
        where = _path(calibration)
        calibration = Calibration.load(where)
    if side is not None and calibration.side is not None and side != calibration.side:
        _warnings.warn(f"side {side} overrides the side of {where} ({calibration.side}): is it the other leg's "
                       "calibration?", stacklevel=2)
    segs, _ = _segments(thigh, shank, max_gap_s, split, rate_hz)
    _k._check_calibration_matches(calibration, segs[0], where, bool(force))
    a = _k._angles(segs, calibration, _params(params, kwargs, "angles"))
    a.side = side if side is not None else calibration.side
    return a


# ---- gait ----------------------------------------------------------------------------------

class GaitResult(dict):
    """gait.json's content (a dict, equal to json.load of the file `kneeimu gait` writes)."""

    def __init__(self, json_text, strides_csv):
        super().__init__(_json.loads(json_text))
        self._json_text = json_text
        self._strides_csv = strides_csv

    def save(self, path, strides=None):
        """Writes gait.json and the strides CSV (default: beside it, NAME_strides.csv), as `kneeimu gait`."""
        path = _path(path)
        if strides is None:
            root, _ = _os.path.splitext(path)
            strides = root + "_strides.csv"
        for p, text in ((_path(strides), self._strides_csv), (path, self._json_text)):
            tmp = p + ".tmp-kneeimu"
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
            _os.replace(tmp, p)

    def to_dataframe(self, side=None):
        """The accepted strides as a pandas DataFrame (side="right" for the other leg's)."""
        import pandas as pd

        s = self["right"] if side == "right" else self
        return pd.DataFrame(s["strides"])

    def events_dataframe(self, side=None):
        """Toe-off, mid-swing and heel-strike events as a pandas DataFrame."""
        import pandas as pd

        s = self["right"] if side == "right" else self
        return pd.DataFrame(s["events"])


def _gait_columns(x, flags):
    if isinstance(x, Angles):
        return x.time_s, x.knee_flexion_deg, x.shank_rate_deg_s, x.flags
    return (*x, flags)


def gait(time_s, knee_flexion_deg=None, shank_rate_deg_s=None, flags=None, *, source="", side=None, right=None,
         right_source="", **params):
    """Gait events, strides, clinical tests: gait.json's content as a GaitResult (a dict).

    time_s [s], knee_flexion_deg [deg], shank_rate_deg_s [deg/s]: angles.csv's columns (arrays of
    one leg), or an Angles as the only argument. Tracks are split where time jumps by more than 1.5
    sample periods, as angles.csv is read. right: the other leg (Angles or a tuple of the three
    arrays): both sides and symmetry. side: the leg of a one-leg analysis, "left" | "right"
    (gait.json's "side", the strides' side column; as `kneeimu gait --side`); default: an Angles'
    side, else unknown; not with right (the legs are then left and right). GaitParams and
    SitToStandParams fields are keywords (min_swing_peak_deg_s=40.0, polarity="auto",
    heel_strike_rule="zero_crossing", ...).
    Equal to `kneeimu gait` on the same numbers (its input is angles.csv, rounded to 4 decimals).
    """
    if isinstance(time_s, Angles):
        cols = _gait_columns(time_s, None)
        if side is None and right is None:
            side = time_s.side
    else:
        if knee_flexion_deg is None or shank_rate_deg_s is None:
            raise TypeError("gait() needs time_s, knee_flexion_deg and shank_rate_deg_s, or an Angles")
        cols = (time_s, knee_flexion_deg, shank_rate_deg_s, flags)
    p, sts = GaitParams(), SitToStandParams()
    _fill([p, sts], params, "gait")
    r = None
    if right is not None:
        rc = _gait_columns(right, None) if isinstance(right, Angles) else tuple(right) + (None,) * (4 - len(right))
        r = (*rc[:4], str(right_source))
    text, strides = _k._gait(*cols, str(source), r, side, p, sts)
    return GaitResult(text, strides)


# ---- simulate ------------------------------------------------------------------------------

def simulate(motion="walking", *, duration_s=30.0, rate_hz=100.0, mounting="upright", side="left", realistic=False,
             **config):
    """A simulated thigh+shank recording with its truth (Simulation), as `kneeimu simulate`.

    motion: "calibration" | "walking" | "sit_to_stand" | "static_hold" | "stairs"; mounting:
    "upright" | "upside_down" | "random"; side: "left" | "right"; realistic: MTw-like sensor
    errors, soft tissue, jitter, gait variability (replaces the noise settings). Every other
    SimConfig field is a keyword (mounting_seed=1, noise_seed=1, packet_loss=0.0, ...).
    """
    c = SimConfig()
    if realistic:
        r = SimConfig.realistic()
        for name in ("realism", "gyr_noise_rad_s", "gyr_bias_rad_s", "gyr_bias_walk_rad_s2", "acc_noise_m_s2"):
            setattr(c, name, getattr(r, name))
    c.motion, c.duration_s, c.rate_hz, c.mounting, c.side = motion, float(duration_s), float(rate_hz), mounting, side
    _fill([c], config, "simulate")
    return _k._simulate(c)


# ---- tables (pandas is optional: imported when asked for) -----------------------------------

def _xyz(prefix, a, unit):
    return {f"{prefix}_{c}_{unit}": a[:, i] for i, c in enumerate("xyz")}


def _recording_dataframe(self):
    """The samples as a pandas DataFrame: counter, acc_{x,y,z}_m_s2, gyr_{x,y,z}_rad_s."""
    import pandas as pd

    return pd.DataFrame({"counter": self.counter, **_xyz("acc", self.acc_m_s2, "m_s2"),
                         **_xyz("gyr", self.gyr_rad_s, "rad_s")})


def _segment_dataframe(self):
    """The aligned samples as a pandas DataFrame: time_s, thigh_/shank_ acc and gyr, flags."""
    import pandas as pd

    cols = {"time_s": self.time_s}
    for seg in ("thigh", "shank"):
        cols.update(_xyz(f"{seg}_acc", getattr(self, f"{seg}_acc_m_s2"), "m_s2"))
        cols.update(_xyz(f"{seg}_gyr", getattr(self, f"{seg}_gyr_rad_s"), "rad_s"))
    cols["flags"] = self.flags
    return pd.DataFrame(cols)


def _angles_dataframe(self):
    """angles.csv's columns as a pandas DataFrame (degrees; acc_only_deg NaN where undefined)."""
    import pandas as pd

    return pd.DataFrame({"time_s": self.time_s, "knee_flexion_deg": self.knee_flexion_deg,
                         "gyr_only_deg": self.gyr_only_deg, "acc_only_deg": self.acc_only_deg,
                         "shank_rate_deg_s": self.shank_rate_deg_s, "flags": self.flags})


Recording.to_dataframe = _recording_dataframe
Segment.to_dataframe = _segment_dataframe
Angles.to_dataframe = _angles_dataframe
