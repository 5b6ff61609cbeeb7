"""gvc-sim end to end: files, their layout, and one-line errors."""

import csv
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin import load_robot
from gvc_pin.cli import main

from conftest import YASUKAWA


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main([str(YASUKAWA), "--out", str(out)]) == 0
    return out


def _read(path):
    with open(path, newline="") as fh:
        assert fh.readline().startswith("# gvc-pin result {")  # the run's metadata, then the header
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_csv_layout(paper_out):
    n = 3
    base = (
        ["t"]
        + [f"{p}_{k}" for p in ("q", "v", "q_des", "v_des", "tau") for k in range(1, n + 1)]
        + ["e_norm", "ev_norm", "kinetic_energy"]
    )
    header, data = _read(paper_out / "classical.csv")
    assert header == base
    assert data.shape == (601, len(base)) and data[0, 0] == 0.0 and data[-1, 0] == 3.0
    header, data = _read(paper_out / "gvc.csv")
    per_joint = [f"{name}_{k}" for name in ("u", "N") for k in range(1, n + 1)]
    energy = [f"quasi_kinetic_energy_{k}" for k in range(1, n + 1)]
    assert header == base + per_joint + ["yinv_norm", *energy]
    # independent facts in the file: e_norm = ‖q_des − q‖, u_3 = v_3, K = Σ ½ N_k u_k²
    col = {h: data[:, i] for i, h in enumerate(header)}
    q = np.column_stack([col[f"q_{k}"] for k in (1, 2, 3)])
    qd = np.column_stack([col[f"q_des_{k}"] for k in (1, 2, 3)])
    np.testing.assert_allclose(col["e_norm"], np.linalg.norm(qd - q, axis=1), rtol=1e-13)
    np.testing.assert_array_equal(col["u_3"], col["v_3"])
    ke = sum(0.5 * col[f"N_{k}"] * col[f"u_{k}"] ** 2 for k in (1, 2, 3))
    np.testing.assert_allclose(ke, col["kinetic_energy"], rtol=1e-10, atol=1e-12)


def test_csv_values_have_full_precision(paper_out):
    with open(paper_out / "gvc.csv") as fh:
        fh.readline()
        fh.readline()
        row = fh.readline().split(",")
    assert row[1] == repr(np.pi / 3 + 0.2)


def test_summary_json(paper_out):
    doc = json.loads((paper_out / "summary.json").read_text())
    assert doc["scenario"]["dt"] == 0.005 and doc["scenario"]["kd"] is None  # each law's default: 9 (eq. 17)
    for name in ("classical", "gvc"):
        res = doc["results"][name]
        assert res["params"]["kd"] == [9.0] * 3 and res["params"]["lambda"] == [12.0] * 3
        assert set(res["at"]) == {"0.5", "1", "1.5", "2", "3"}
        assert len(res["max_abs_tau"]) == 3
    # the table's numbers recomputed from the CSV's states: ‖θ_d − θ‖, max |τ|, and ‖Υ⁻¹‖₂ = ‖Lᵀ‖₂
    # with L from a Cholesky factor of M computed here
    header, data = _read(paper_out / "gvc.csv")
    col = {h: data[:, i] for i, h in enumerate(header)}
    q = np.column_stack([col[f"q_{k}"] for k in (1, 2, 3)])
    qd = np.column_stack([col[f"q_des_{k}"] for k in (1, 2, 3)])
    tau = np.column_stack([col[f"tau_{k}"] for k in (1, 2, 3)])
    gvc = doc["results"]["gvc"]
    assert gvc["at"]["3"]["e_norm"] == pytest.approx(np.linalg.norm(qd[-1] - q[-1]), rel=1e-12)
    np.testing.assert_allclose(gvc["max_abs_tau"], np.abs(tau).max(axis=0), rtol=1e-12)
    robot = load_robot(YASUKAWA)
    data_ = robot.model.createData()
    norms = []
    for qk in q:
        Lc = np.linalg.cholesky(pin.crba(robot.model, data_, qk))
        norms.append(np.linalg.norm((Lc / np.diag(Lc)).T, 2))
    assert gvc["min_yinv_norm"] == pytest.approx(min(norms), rel=1e-10) and min(norms) > 1


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--kd", "-1"], "--kd must be positive"),
        (["--kd", "1,2"], "--kd has 2 values for 3 joints"),
        (["--lambda", "abc"], "is not a number"),
        (["--dt", "0"], "must be a positive number"),
        (["--duration", "nan"], "must be a positive number"),
        (["--ordering", "cholesky"], "invalid choice"),
        (["--speed", "2"], "--speed sets the replay speed of --view"),
    ],
)
def test_bad_options_exit_2_with_one_line(args, fragment, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        code = main([str(YASUKAWA), "--out", str(tmp_path), *args])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_missing_file_is_one_line_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "gvc_pin.cli", str(tmp_path / "nope.urdf"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "nope.urdf" in proc.stderr
