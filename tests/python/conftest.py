"""Shared fixtures: the command line (results must equal its files), ../shared, simulated trials.

ctest (python/CMakeLists.txt) sets PYTHONPATH to the build tree's module, KNEEIMU_CLI and
KNEEIMU_SHARED_DIR.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
CLI = os.environ.get("KNEEIMU_CLI", str(HERE.parents[1] / "build" / "kneeimu"))
SHARED = Path(os.environ.get("KNEEIMU_SHARED_DIR", str(HERE.parents[2] / "shared")))
WALK_DIR = "data/neura-walk-left"
WALK_THIGH = f"{WALK_DIR}/S02-Trial-Walk-1-000_00B40C45.txt"
WALK_SHANK = f"{WALK_DIR}/S02-Trial-Walk-1-000_00B40C44.txt"


def run_cli(*args, cwd=None, ok=True):
    """Runs `kneeimu ARGS`; returns (exit status, stdout, stderr); asserts success when ok."""
    p = subprocess.run([CLI, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300)
    if ok:
        assert p.returncode == 0, f"kneeimu {' '.join(map(str, args))} failed: {p.stderr}"
    return p.returncode, p.stdout, p.stderr


def shared(rel):
    """A path under ../shared, skipping the test where it is absent."""
    p = SHARED / rel
    if not p.exists():
        pytest.skip(f"../shared absent ({p}): real-data test skipped")
    return p


def read_angles_csv(path):
    """angles.csv's columns as float arrays (acc_only_deg NaN where empty)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    cols = {}
    for i, name in enumerate(header):
        cols[name] = np.array([float(r[i]) if r[i] != "" else np.nan for r in rows])
    return cols


def load_json(path):
    with open(path) as f:
        return json.load(f)


@pytest.fixture(scope="session")
def cli():
    if not Path(CLI).exists():
        pytest.fail(f"the kneeimu command line is not at {CLI} (set KNEEIMU_CLI)")
    return CLI


@pytest.fixture(scope="session")
def sim_trial(tmp_path_factory, cli):
    """A simulated calibration and walk (random mounting, as the README's example) and the
    command line's calibration.json, angles.csv, angles.mot, gait.json of them."""
    d = tmp_path_factory.mktemp("sim")
    run_cli("simulate", "--motion", "calibration", "--duration", "20", "--mounting", "random", "-o", d / "cal")
    run_cli("simulate", "--motion", "walking", "--duration", "30", "--mounting", "random", "-o", d / "walk")
    run_cli("calibrate", "--thigh", d / "cal_thigh.txt", "--shank", d / "cal_shank.txt", "-o", d / "calibration.json")
    run_cli("angle", "--calibration", d / "calibration.json", "--thigh", d / "walk_thigh.txt", "--shank",
            d / "walk_shank.txt", "-o", d / "angles.csv")
    run_cli("angle", "--calibration", d / "calibration.json", "--thigh", d / "walk_thigh.txt", "--shank",
            d / "walk_shank.txt", "-o", d / "angles.mot")
    run_cli("gait", "--angles", d / "angles.csv", "-o", d / "gait.json")
    return d


@pytest.fixture(scope="session")
def real_trial(tmp_path_factory, cli):
    """neura-walk-left calibrated from itself by the command line, its angles and gait."""
    thigh, shank = shared(WALK_THIGH), shared(WALK_SHANK)
    d = tmp_path_factory.mktemp("real")
    run_cli("calibrate", "--thigh", thigh, "--shank", shank, "-o", d / "calibration.json")
    run_cli("angle", "--calibration", d / "calibration.json", "--thigh", thigh, "--shank", shank, "-o",
            d / "angles.csv")
    run_cli("gait", "--angles", d / "angles.csv", "-o", d / "gait.json")
    return d, thigh, shank
