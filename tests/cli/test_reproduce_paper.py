"""The reproduction scripts (scripts/reproduce_paper.py, scripts/paper/): the measures the
ledger quotes on synthetic probe records, the integrator override, sections added to an earlier
reproduction with --only, and bad --span values refused before any work (exit 2).
No simulation runs here (reproduce_paper.sh --quick is the end-to-end check); serial only."""

import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import ROOT, world

sys.path.insert(0, str(ROOT / "scripts"))
from paper import experiments, runner  # noqa: E402

pytestmark = pytest.mark.skipif(world().size > 1, reason="serial: files and subprocesses")


def record(path, t, y, name="midpoint"):
    with h5py.File(path, "w") as f:
        f["time"] = t
        ds = f.create_dataset(f"probes/{name}", data=np.column_stack([y, 0 * y]))
        ds.attrs["columns"] = ["transverse", "axial"]
    return str(path)


def test_oscillation_measures_the_vibration_about_the_slow_motion(tmp_path):
    t = np.linspace(0.0, 1.0, 20001)
    a, f = 1e-3, 200.0
    y = 0.5 * t**2 + a * np.sin(2 * math.pi * f * t)      # slow drift + a vibration
    rms = experiments.oscillation(record(tmp_path / "r.h5", t, y), 1 / f, 0.5)
    assert rms == pytest.approx(a / math.sqrt(2), rel=2e-2)
    coarse = experiments.oscillation(record(tmp_path / "r.h5", t, y), 1 / f, 0.5, dt=1e-4)
    assert coarse == pytest.approx(a / math.sqrt(2), rel=2e-2)      # resampled at dt
    # without the vibration: at most the half-sample shift of an even window (slope × dt)
    dt = t[1] - t[0]
    assert experiments.oscillation(record(tmp_path / "s.h5", t, 0.5 * t**2), 1 / f) < dt


def test_late_peak_to_peak_of_a_run_shorter_than_the_window_is_none(tmp_path):
    t = np.linspace(0.0, 0.005, 51)                  # the damped TLISMNI/Adams run of §8.5
    path = record(tmp_path / "short.h5", t, np.sin(t))
    assert experiments._late_ptp(path, 0.01) is None
    assert experiments._late_ptp(path, 0.0025) == pytest.approx(np.sin(0.005) - np.sin(0.0025))


def test_integrator_override_is_a_toml_inline_table():
    assert runner.integrator("ts_alpha", 0.1, None, tol=1e-6, outer=None) == \
        '{method = "ts_alpha", t_end = 0.1, tol = 1e-06}'
    assert runner.integrator("tlismni_hht", 0.02, 2.5e-4, outer="newton") == \
        '{method = "tlismni_hht", t_end = 0.02, dt = 0.00025, outer = "newton"}'


def test_only_adds_sections_to_an_earlier_reproduction(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    import reproduce_paper

    (tmp_path / "claims.json").write_text(json.dumps(
        {"quick": True, "sections": {"8.4": {"figures": [], "tables": [], "claims": {"x": 1},
                                             "duration_s": 1.0}}}))
    assert set(reproduce_paper.earlier_sections(tmp_path, True)) == {"8.4"}
    assert reproduce_paper.earlier_sections(tmp_path, False) == {}    # other spans: not mixed
    (tmp_path / "runs.json").write_text(json.dumps([{"id": "a"}, {"id": "b"}]))
    r = runner.Runner(tmp_path, keep=True)
    assert [row["id"] for row in r.kept] == ["a", "b"]
    assert runner.Runner(tmp_path).kept == []


@pytest.mark.parametrize("span", ["8.9_fig=1", "8.2_fig=abc", "8.2_fig=0"])
def test_bad_span_is_refused_before_any_work(tmp_path, span):
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"),
                          "--span", span, "--out-dir", str(out)],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2
    assert "--span" in res.stderr and span in res.stderr
    assert not out.exists()
