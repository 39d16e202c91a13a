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


# ---------------------------------------------------------------- work_precision option logic
def work_precision():
    import importlib.util
    spec = importlib.util.spec_from_file_location("work_precision",
                                                  ROOT / "scripts" / "work_precision.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_work_precision_study_settings():
    """--study fills scene, sets, horizon, methods and ladders from the table; --ladder,
    --methods, --set and --t-end override; a study publishes into docs/work_precision."""
    wp = work_precision()
    _, args = wp.arguments(["--study", "pendulum_2e9"])
    cfg = wp.settings(args)
    st = wp.STUDIES["pendulum_2e9"]
    assert cfg["scene"] == st["scene"] and cfg["sets"] == st["sets"]
    assert cfg["t_end"] == st["t_end"] and cfg["ref_dt"] == st["ref_dt"]
    assert cfg["methods"] == list(st["ladders"]) and cfg["ladders"] == st["ladders"]
    assert cfg["publish"].endswith("docs/work_precision/pendulum_2e9")
    _, args = wp.arguments(["--study", "pendulum_2e9", "--methods", "ts_alpha", "tlismni_hht",
                            "--ladder", "ts_alpha=1e-3,5e-4", "--t-end", "0.01",
                            "--set", "bodies.bar.elements=4", "--no-publish"])
    cfg = wp.settings(args)
    assert cfg["ladders"] == {"ts_alpha": [1e-3, 5e-4],
                              "tlismni_hht": st["ladders"]["tlismni_hht"]}
    assert cfg["t_end"] == 0.01 and cfg["sets"][-1] == "bodies.bar.elements=4"
    assert cfg["publish"] is None
    # without a study: the defaults, --dts for the fixed-step ladders, ref_dt = min dt / 16
    _, args = wp.arguments(["--scene", "x.toml", "--methods", "ts_alpha", "tlismni_hht",
                            "explicit_adams", "--dts", "1e-3", "2e-4"])
    cfg = wp.settings(args)
    assert cfg["ladders"] == {"ts_alpha": [1e-3, 2e-4],
                              "tlismni_hht": list(wp.DTS_FUNCTIONAL),
                              "explicit_adams": list(wp.TOLS_EXPLICIT)}
    assert cfg["ref_dt"] == pytest.approx(2e-4 / 16)
    with pytest.raises(ValueError, match="unknown method"):
        wp.settings(wp.arguments(["--scene", "x.toml", "--ladder", "nope=1"])[1])


def test_work_precision_paper_points_and_budget():
    """The paper's settings are marked (TLISMNI/Adams at tol 1e-6, every TLISMNI/HHT α = −0.3
    functional point); --max-steps goes into every run's table."""
    wp = work_precision()
    runs = wp.plan(["tlismni_adams", "tlismni_hht", "ts_alpha"], 0.01,
                   {"tlismni_adams": [1e-4, 1e-6], "tlismni_hht": [5e-7],
                    "ts_alpha": [1e-4]}, max_steps=1000)
    assert [r["paper"] for r in runs] == [False, True, True, False]
    assert all("max_steps = 1000" in r["table"] for r in runs)


def test_work_precision_reference_estimate_and_flags():
    """Richardson over h, 2h, 4h: an O(h²) error gives order 2 and error/3 of the two finest;
    a run within the reference's error is flagged, and so is its explicit-Adams speedup."""
    wp = work_precision()
    exact, c, h = 1.0, 0.3, 1e-3
    sol = [{"tip": [exact + c * (k * h) ** 2, 0.0]} for k in (1, 2, 4)]
    est, order = wp.richardson(*sol)
    assert order["tip"] == pytest.approx(2.0)
    assert est["tip"] == pytest.approx(c * h ** 2, rel=1e-6)
    runs = [{"method": "explicit_adams", "setting": {"tol": 1e-6}, "error": 1e-12,
             "cpu_s": 10.0, "at_reference_accuracy": ["tip"]},
            {"method": "explicit_adams", "setting": {"tol": 1e-4}, "error": 1e-9, "cpu_s": 9.0,
             "at_reference_accuracy": []},
            {"method": "ts_alpha", "setting": {"dt": 1e-5}, "error": 5e-10, "cpu_s": 0.5,
             "at_reference_accuracy": []}]
    sp = wp.speedups(runs)
    assert sp[0]["fastest"] is None and sp[0]["at_reference_accuracy"]
    assert sp[1]["fastest"] == "ts_alpha" and sp[1]["ratio"] == pytest.approx(18.0)


@pytest.mark.parametrize("name", sorted(work_precision().STUDIES))
def test_work_precision_studies_are_valid(name):
    """Every published study names a valid scene, probes it has and ladders of known
    methods, and its reference step is below every fixed-step ladder step."""
    from ancf_petsc.scene import load_scene

    wp = work_precision()
    cfg = wp.settings(wp.arguments(["--study", name])[1])
    load_scene(ROOT / cfg["scene"], cfg["sets"])
    names = wp.scene_probes(ROOT / cfg["scene"], cfg["sets"])
    pin = None if cfg["pin"] == "pin" and "pin" not in names else cfg["pin"]
    probes = wp.resolve_probes(names, cfg["tip"], cfg["mid"], pin, cfg["pin_columns"],
                               cfg["deform"])
    assert probes["tip"] in names
    assert set(cfg["ladders"]) <= set(wp.LADDERS)
    fixed = [v for k, vs in cfg["ladders"].items()
             if wp.LADDERS[k][2] == "dt" and k != "tlismni_hht" for v in vs]
    assert cfg["ref_dt"] < min(fixed)
    if "tlismni_adams" in cfg["ladders"]:
        assert 1e-6 in cfg["ladders"]["tlismni_adams"]          # the paper's point
    if cfg["ref_use"] == "ref2":
        assert cfg["ref2"] and cfg["ref3"]                      # a reference and its check


def test_work_precision_bad_probe_is_refused():
    wp = work_precision()
    with pytest.raises(ValueError, match="no probe 'nope'"):
        wp.resolve_probes({"tip": "position"}, "tip", None, None, None, ["nope"])


def test_work_precision_reference_choice(monkeypatch):
    """The reference's accuracy is the larger of the Richardson estimate and the second
    method's distance; with ref_use = "ref2" the second method is the solution and its
    accuracy is the distance to the third."""
    wp = work_precision()
    c, h = 1e-3, 1e-4
    sols = {"ts1": [1.0 + c * h ** 2, 0.0], "ts2": [1.0 + c * (2 * h) ** 2, 0.0],
            "ts4": [1.0 + c * (4 * h) ** 2, 0.0], "r2": [1.0 + 1e-15, 0.0],
            "r3": [1.0 + 4e-15, 0.0]}
    monkeypatch.setattr(wp, "sweep", lambda scene, sets, tables, out, jobs: [
        {"status": "complete", "result": k, "summary": {"cpu_time_s": 1.0}, "elapsed_s": 2.0}
        for k in list(sols)[:len(tables)]])
    monkeypatch.setattr(wp, "measures", lambda path, probes: {"t": 1.0, "tip": sols[path]})
    ref = wp.reference("s", [], 1.0, h, "out", 1, {}, ref2={"method": "explicit_adams"})
    assert ref["solution"] == "ts_alpha" and ref["tip"] == sols["ts1"]
    assert ref["observed_order"]["tip"] == pytest.approx(2.0)
    assert ref["accuracy"]["tip"] == pytest.approx(c * h ** 2)     # > the distance to r2
    assert ref["cpu_s_all"] == 4.0 and ref["elapsed_s"] == 8.0
    ref = wp.reference("s", [], 1.0, h, "out", 1, {}, ref2={"method": "explicit_adams"},
                       ref3={"method": "tlismni_adams"}, use="ref2")
    assert ref["solution"] == "ref2" and ref["tip"] == sols["r2"]
    assert ref["accuracy"]["tip"] == pytest.approx(3e-15, rel=1e-3)
    with pytest.raises(SystemExit, match="third method"):
        wp.reference("s", [], 1.0, h, "out", 1, {}, ref2={"method": "explicit_adams"},
                     use="ref2")
