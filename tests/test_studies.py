"""The study scripts built on ``ancf-petsc sweep``: scripts/work_precision.py (error against CPU
time over a ladder of settings per method) and scripts/hard_cases.py (stiff, incompressible,
singular cases: "ok" / "refused" / "failed"). They spawn their runs as processes, so they run
serially only (one rank)."""

import json
import subprocess
import sys

import pytest

from conftest import ROOT, world

serial = pytest.mark.skipif(world().size > 1, reason="spawns its runs as processes")


def script(name, *args):
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / name), *args], cwd=ROOT,
                         capture_output=True, text=True, timeout=1200)
    return res.returncode, json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


@serial
def test_work_precision_ladder_errors_fall(tmp_path):
    """Two methods × two settings on the §8.1 cantilever (5 ms): the JSON has every run's
    errors and counters, the errors fall as the settings tighten, the diagram is written."""
    status, doc, err = script("work_precision.py", "--scene", "examples/cantilever_dynamic.toml",
                              "--t-end", "0.005", "--methods", "ts_alpha", "ts_alpha_adaptive",
                              "--dts", "2e-4", "1e-4", "--tols", "1e-5", "1e-7",
                              "--out-dir", str(tmp_path), "--publish", str(tmp_path / "pub"))
    assert status == 0, err
    assert doc["scene"] == "cantilever_dynamic" and doc["quantity"] == "tip"
    assert doc["reference"]["dt"] == pytest.approx(1e-4 / 16)
    assert doc["reference"]["error_estimate"]["tip"] < 1e-7
    runs = doc["runs"]
    assert [(r["method"], r["setting"]) for r in runs] == [
        ("ts_alpha", {"dt": 2e-4}), ("ts_alpha", {"dt": 1e-4}),
        ("ts_alpha_adaptive", {"tol": 1e-5}), ("ts_alpha_adaptive", {"tol": 1e-7})]
    for r in runs:
        assert set(r) >= {"method", "setting", "cpu_s", "error", "steps", "force_evaluations"}
        assert r["cpu_s"] > 0 and r["steps"] > 0 and r["error"] == r["errors"]["tip"]
    assert runs[1]["error"] < 0.5 * runs[0]["error"]          # second order: ÷4 per halving
    assert runs[3]["error"] < runs[2]["error"]
    assert (tmp_path / "work_precision.png").stat().st_size > 10000
    assert (tmp_path / "pub.png").exists() and (tmp_path / "pub.json").exists()
    # a rerun resumes: every run is skipped, the same errors come back
    status, again, _ = script("work_precision.py", "--scene", "examples/cantilever_dynamic.toml",
                              "--t-end", "0.005", "--methods", "ts_alpha", "ts_alpha_adaptive",
                              "--dts", "2e-4", "1e-4", "--tols", "1e-5", "1e-7",
                              "--out-dir", str(tmp_path))
    assert status == 0 and [r["error"] for r in again["runs"]] == [r["error"] for r in runs]


@serial
def test_hard_case_elastica(tmp_path):
    status, doc, err = script("hard_cases.py", "--quick", "--cases", "elastica_k10",
                              "--out-dir", str(tmp_path))
    assert status == 0, err
    assert doc == {"elastica_k10": {"static": "ok"}}


@serial
@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hard_cases_quick_report_no_failure(tmp_path):
    status, doc, err = script("hard_cases.py", "--quick", "--out-dir", str(tmp_path))
    failed = {c: {m: v for m, v in r.items() if v.startswith("failed")} for c, r in doc.items()}
    assert status == 0, {c: f for c, f in failed.items() if f}
    assert all(v == "ok" or v.startswith("refused") for r in doc.values() for v in r.values())
