"""The partial result file (ancf_petsc.io.stream): layout, provenance, streaming by rows and by
wall time, the step log, marking, closing complete (moved onto the result) or incomplete (kept).
Each rank writes its own files (tmp_path is per rank), so the tests are collective-free."""

import os
import shutil

import h5py
import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.io import stream as st
from ancf_petsc.io.results import write_hdf5
from ancf_petsc.scene import load_scene
from conftest import example

SCENE = load_scene(example("cantilever_static.toml"), ["integrator.dt=0.5"])


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def peek(path):
    """The file as it is on disk now -- what a kill would leave: a byte copy, opened with h5py
    (the writer keeps the file open, and HDF5 would share its in-memory state in-process)."""
    copy = f"{path}.copy"
    shutil.copyfile(path, copy)
    with h5py.File(copy, "r") as f:
        out = {k: f[k][:] for k in f.keys() | {"probes/tip"} if k in f and
               isinstance(f[k], h5py.Dataset)}, dict(f.attrs)
        out[0].update({f"integrator/{k}": f["integrator"][k][:] for k in f.get("integrator", {})})
    os.remove(copy)
    return out


def make(tmp_path, **kw):
    s = st.ResultStream(str(tmp_path / "r.h5"), SCENE, **kw)
    s.add_series("time")
    s.add_series("probes/tip", 3, {"columns": ["x", "y", "z"]})
    return s


def test_partial_path_is_beside_the_result():
    assert st.partial_path("results/x.h5") == "results/x.partial.h5"
    assert st.partial_path("/a/b.c/run.hdf5") == "/a/b.c/run.partial.hdf5"
    assert st.partial_path("run") == "run.partial.h5"


def test_created_with_provenance_and_marked_incomplete(tmp_path):
    s = make(tmp_path)
    data, attrs = peek(s.path)
    assert attrs["complete"] == False                          # noqa: E712 (numpy bool)
    assert attrs["reason"] == st.KILLED
    assert "[bodies.beam]" in attrs["scene_text"] and "integrator.dt=0.5" in attrs["scene_text"]
    assert attrs["scene_source"].endswith("cantilever_static.toml")
    assert attrs["scene_overrides"] == '["integrator.dt=0.5"]'
    for key in ("command", "ancf_petsc_version", "petsc_version", "created"):
        assert attrs[key]
    assert data["time"].shape == (0,) and data["probes/tip"].shape == (0, 3)
    assert not (tmp_path / "r.h5").exists()
    s.close(False, "test")


def test_rows_are_flushed_first_then_every_n_rows(tmp_path):
    s = make(tmp_path, flush_rows=4, flush_seconds=1e9)
    for k in range(10):
        s.append({"time": float(k), "probes/tip": [k, 2 * k, 3 * k]})
        on_disk = len(peek(s.path)[0]["time"])
        assert on_disk == {0: 1, 1: 1, 2: 1, 3: 1, 4: 5, 5: 5, 6: 5, 7: 5, 8: 9, 9: 9}[k]
    assert s.rows() == 10
    path = s.close(True, attrs={"method": "static"})
    assert path == s.out
    with h5py.File(s.out) as f:
        np.testing.assert_array_equal(f["time"][:], np.arange(10.0))
        np.testing.assert_array_equal(f["probes/tip"][:], np.arange(10.0)[:, None] * [1, 2, 3])
        assert list(f["probes/tip"].attrs["columns"]) == ["x", "y", "z"]
        assert f.attrs["complete"] == True                     # noqa: E712
        assert "reason" not in f.attrs
        assert f.attrs["method"] == "static"
        assert f["time"].maxshape == (None,) and f["time"].fillvalue != f["time"].fillvalue
    assert not (tmp_path / "r.partial.h5").exists()


def test_rows_are_flushed_after_the_wall_time_interval(tmp_path):
    clock = Clock()
    s = make(tmp_path, flush_rows=10**6, flush_seconds=5.0, clock=clock)
    s.append({"time": 0.0, "probes/tip": [0, 0, 0]})          # the first row: at once
    for k in range(1, 4):
        clock.now = k
        s.append({"time": float(k), "probes/tip": [k, k, k]})
    assert len(peek(s.path)[0]["time"]) == 1
    clock.now = 5.0
    s.append({"time": 4.0, "probes/tip": [4, 4, 4]})
    assert len(peek(s.path)[0]["time"]) == 5
    s.close(False, "stopped")


def test_defaults_are_sane():
    assert st.FLUSH_ROWS == 1000 and st.FLUSH_SECONDS == 5.0


def test_step_log_is_streamed_as_it_grows(tmp_path):
    log = {"t": [], "h": []}
    s = st.ResultStream(str(tmp_path / "r.h5"), SCENE, flush_rows=2, step_log=lambda: log)
    s.add_series("time")
    for k in range(5):
        log["t"].append(0.1 * k)
        log["h"].append(0.1)
        s.append({"time": 0.1 * k})
    data = peek(s.path)[0]
    assert len(data["integrator/t"]) == 5 and len(data["integrator/h"]) == 5   # flushed at k = 4
    log["t"].append(0.5)
    log["h"].append(0.1)
    s.close(True)
    with h5py.File(s.out) as f:
        np.testing.assert_allclose(f["integrator/t"][:], 0.1 * np.arange(6))


def test_incomplete_close_keeps_the_partial_file_and_the_earlier_result(tmp_path):
    earlier = tmp_path / "r.h5"
    write_hdf5(str(earlier), {"time": (np.array([7.0]), {})}, {"method": "old"}, SCENE)
    before = earlier.read_bytes()
    s = make(tmp_path, flush_rows=100)
    for k in range(3):
        s.append({"time": float(k), "probes/tip": [k, k, k]})
    path = s.close(False, "interrupted by SIGTERM at t = 2 s", {"t_final": 2.0})
    assert path == s.path and earlier.read_bytes() == before
    with h5py.File(path) as f:
        assert f.attrs["complete"] == False                    # noqa: E712
        assert f.attrs["reason"] == "interrupted by SIGTERM at t = 2 s"
        assert f.attrs["t_final"] == 2.0
        assert len(f["time"]) == 3 and len(f["probes/tip"]) == 3


def test_mark_flushes_and_records_the_reason_at_once(tmp_path):
    s = make(tmp_path, flush_rows=100)
    for k in range(3):
        s.append({"time": float(k), "probes/tip": [k, k, k]})
    assert len(peek(s.path)[0]["time"]) == 1
    s.mark("interrupted by SIGTERM")
    data, attrs = peek(s.path)
    assert len(data["time"]) == 3 and attrs["reason"].startswith("interrupted by SIGTERM")
    s._busy = True                      # a signal that arrives inside the stream is deferred
    s.series["time"].rows.append(3.0)
    s.mark("interrupted by SIGINT")
    assert peek(s.path)[1]["reason"].startswith("interrupted by SIGTERM")
    s._busy = False
    s.close(False, "x")


def test_a_second_writer_of_the_same_file_is_refused(tmp_path):
    s = make(tmp_path)
    with pytest.raises(OSError):
        st.ResultStream(str(tmp_path / "r.h5"), SCENE)
    s.close(False, "x")


def test_abandon_records_the_reason_and_never_raises(tmp_path):
    s = make(tmp_path)
    s.append({"time": 0.0, "probes/tip": [0, 0, 0]})
    s.abandon("internal error: ValueError: boom")
    s.abandon("again")                                         # closed already: no error
    with h5py.File(s.path) as f:
        assert f.attrs["reason"] == "internal error: ValueError: boom"
        assert f.attrs["complete"] == False                    # noqa: E712
