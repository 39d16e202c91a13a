"""The numba cache key (`ancf_petsc.jit`): a kernel is recompiled when any numba module of the
package changes, not only its own file (numba's default, which loads stale kernels after an
edit of a law module alone)."""

import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import ancf_petsc
from ancf_petsc import jit
from ancf_petsc.kernels import elastic3d

PACKAGE = Path(ancf_petsc.__file__).resolve().parent


def test_every_numba_module_imports_the_cache_key_first():
    """Each module that uses numba imports `ancf_petsc.jit` before its first decorator, so the
    locator is installed whatever module is imported first."""
    modules = jit.numba_modules(PACKAGE)
    names = {p.relative_to(PACKAGE).as_posix() for p in modules}
    assert {"jit.py", "kernels/elastic3d.py", "materials/neo_hookean.py",
            "loads/pressure.py"} <= names
    for p in modules:
        if p.name == "jit.py":
            continue
        text = p.read_text()
        imp = re.search(r"^from \.+(jit import|\s*import jit)|^from \.\. import jit", text, re.M)
        deco = re.search(r"^@njit", text, re.M)
        assert imp is not None, f"{p} uses numba but does not import ancf_petsc.jit"
        assert deco is None or imp.start() < deco.start(), f"{p}: import jit before @njit"


def test_package_kernels_use_the_package_stamp():
    impl = elastic3d.internal_forces._cache._impl
    assert isinstance(impl.locator, jit.LOCATOR)
    assert impl.locator.get_source_stamp() == jit.source_stamp(PACKAGE)


def test_stamp_covers_every_numba_module_and_nothing_else(tmp_path):
    """On a copy of the package: editing any numba module (a law, a kernel, the pressure load)
    changes the stamp; editing a module without numba (the CLI) does not."""
    root = tmp_path / "ancf_petsc"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    base = jit.source_stamp(root)
    assert base == jit.source_stamp(PACKAGE)
    for rel in ("materials/neo_hookean.py", "kernels/dispatch.py", "loads/pressure.py"):
        f = root / rel
        text = f.read_text()
        f.write_text(text + "\n# edited\n")
        assert jit.source_stamp(root) != base, rel
        f.write_text(text)
        assert jit.source_stamp(root) == base
    (root / "cli.py").write_text((root / "cli.py").read_text() + "\n# edited\n")
    assert jit.source_stamp(root) == base


TOY_LAW = "from numba import njit\n\n\n@njit(cache=True, inline='always')\ndef law(x):\n    return {} * x\n"
TOY_KERNEL = textwrap.dedent("""\
    import sys
    from pathlib import Path
    from numba import njit
    if sys.argv[1] == "stamped":
        from ancf_petsc.jit import install
        install(Path(__file__).resolve().parent)
    from law import law


    @njit(cache=True)
    def kernel(x):
        return law(x)


    print(kernel(1.0))
""")


def _run(d: Path, mode: str) -> float:
    out = subprocess.run([sys.executable, str(d / "kernel.py"), mode], cwd=d, check=True,
                         capture_output=True, text=True, env={"PYTHONPATH": f"{d}:{PACKAGE.parent}",
                                                              "NUMBA_NUM_THREADS": "1"})
    return float(out.stdout.split()[-1])


def test_edit_of_an_inlined_callee_recompiles_the_cached_caller(tmp_path):
    """End to end on a two-file toy package: a cached kernel inlining a law of another file.
    With the package stamp an edit of the law alone gives the new result on the next run;
    with numba's own stamp (the control) the stale kernel is loaded."""
    results = {}
    for mode in ("stamped", "plain"):
        d = tmp_path / mode
        d.mkdir()
        (d / "kernel.py").write_text(TOY_KERNEL)
        (d / "law.py").write_text(TOY_LAW.format(1.0))
        assert _run(d, mode) == 1.0                 # compiles and caches
        assert _run(d, mode) == 1.0                 # from the cache
        (d / "law.py").write_text(TOY_LAW.format(2.0))   # edit the callee only
        results[mode] = _run(d, mode)
    assert results["stamped"] == 2.0
    assert results["plain"] == 1.0, "numba now tracks callees itself: the stamp may go"
