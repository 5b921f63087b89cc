"""The one abi3 wheel installs and runs on every CPython ≥ 3.11 the machine has, without a Rust toolchain
(``mocapflow demo``, the notebook widget, the example notebooks); the sdist carries the built editor and
widget, and installed without a Rust toolchain it falls back to the numpy reference.

What is honest and what is fast here:

- the wheel is the one ``make wheel`` builds (``$MOCAPFLOW_WHEEL``), else built once for this module
  by maturin into a temporary folder (cargo reuses ``native/target``, the git-ignored build cache
  that ``pip install -e .`` fills anyway, so a rebuild compiles only the kernel crate);
- the interpreters are every CPython from 3.11 on found here (:data:`PYTHONS`: the one the test venv was
  made from, ``/usr/bin`` (Debian's), ``PATH`` and pyenv's versions, never a pyenv shim), each distinct
  version once; a minor version with none is skipped with that reason. Each gets a new virtual environment (``python -m
  venv``, no system site packages) without mocapflow; the wheel's dependencies come from the package
  index through pip's cache (binary wheels only, no compiler needed). There the wheel runs without
  anywidget (``mocapflow.show`` says what to install), then with ``mocapflow[notebook,interop]``,
  ipykernel and nbclient: a widget's output and its commands, and the three example notebooks executed
  on that interpreter's kernel;
- the gait plug-in and the sdist are tried in one more fresh environment, on the test venv's interpreter;
- every command runs with a ``PATH`` from which each folder holding ``cargo`` or ``rustc`` is removed
  (checked), from an empty working folder, so ``import mocapflow`` can only find the installed copy;
- the sdist is the one ``maturin sdist`` builds (as ``make sdist``) into a temporary folder; installed with
  the same ``PATH``, the build backend must pick setuptools, the package must warn and run on numpy, and
  the editor and the widget's front end must be installed with it;
- the gait plug-in's wheel is the one ``make wheel`` builds (``$MOCAPFLOW_GAIT_WHEEL``), else built by
  ``pip wheel`` from a copy of ``plugins/mocapflow-gait`` (setuptools writes a build folder beside the
  sources); installed beside mocapflow's, it must be found as a plug-in and write a report.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
GAIT = REPO / "plugins" / "mocapflow-gait"
SAMPLE = "c3d/c3dorg_Eb015pi.c3d"
WIDGET_JS = "mocapflow/display/static/widget.js"
MINORS = ("3.11", "3.12", "3.13", "3.14")
"""The CPython versions the abi3-py311 wheel is for that are looked for (a later one only if it is found)."""


def _version(python: str) -> str | None:
    """``"3.12.1"``: the CPython version of the interpreter ``python``, or None if it does not run (or has no venv)."""
    try:
        out = subprocess.run([python, "-c", "import sys, venv; print('%d.%d.%d' % sys.version_info[:3])"],
                             capture_output=True, text=True, timeout=60)
    except OSError:
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _find_pythons() -> dict[str, str | None]:
    """Every CPython interpreter of :data:`MINORS` found here, by its full version (``"3.11.2"``: path): the
    test venv's own, Debian's in ``/usr/bin``, those on ``PATH`` and pyenv's versions (never a pyenv shim);
    a minor version with none maps to None (skipped, with the reason)."""
    base = getattr(sys, "_base_executable", sys.executable)
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    found: dict[str, str | None] = {}
    seen: set[str] = set()
    for minor in MINORS:
        candidates = [base, f"/usr/bin/python{minor}", shutil.which(f"python{minor}"),
                      *sorted(str(p) for p in pyenv.glob(f"{minor}.*/bin/python{minor}"))]
        for python in candidates:
            if not python or "/shims/" in python or not Path(python).is_file():
                continue
            real = os.path.realpath(python)
            version = _version(python) if real not in seen else None
            seen.add(real)
            if version and version.rsplit(".", 1)[0] == minor and version not in found:
                found[version] = python
        if not any(v.rsplit(".", 1)[0] == minor for v in found):
            found[minor] = None
    return found


PYTHONS = _find_pythons()
"""The interpreters the wheel is tried on, by version (here 3.11.2, Debian's; 3.11.7, 3.12.1, 3.13.0, pyenv's)."""


def _no_rust_path(extra: Path) -> str:
    keep = [p for p in os.environ.get("PATH", "/usr/bin:/bin").split(os.pathsep)
            if p and not any((Path(p) / tool).exists() for tool in ("cargo", "rustc"))]
    path = os.pathsep.join([str(extra), *keep])
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    return path


class Env:
    """A fresh venv and the environment its commands run in."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.bin = root / "venv" / "bin"
        self.cwd = root / "work"
        self.cwd.mkdir()
        self.env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV", "CARGO",
                                                                                "RUSTUP", "MOCAPFLOW"))}
        self.env.update(PATH=_no_rust_path(self.bin), PIP_DISABLE_PIP_VERSION_CHECK="1", PYTHONNOUSERSITE="1",
                        HOME=os.environ.get("HOME", str(root)), MPLBACKEND="Agg")

    def run(self, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
        out = subprocess.run(list(args), cwd=self.cwd, env=self.env, capture_output=True, text=True, timeout=timeout)
        assert out.returncode == 0, f"{' '.join(args)} failed ({out.returncode}):\n{out.stdout[-3000:]}\n" \
                                    f"{out.stderr[-3000:]}"
        return out

    def python(self, code: str) -> subprocess.CompletedProcess:
        return self.run(str(self.bin / "python"), "-c", code)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    given = os.environ.get("MOCAPFLOW_WHEEL")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "maturin", "build", "--release", "--compatibility", "pypi",
                    "-i", sys.executable, "--out", str(out)], cwd=REPO, check=True, capture_output=True,
                   timeout=1200)
    (found,) = out.glob("mocapflow-*.whl")
    return found


def _fresh(root: Path, python: str, wheel: Path) -> Env:
    """A new virtual environment of ``python`` under ``root`` with ``wheel`` (and its dependencies) installed."""
    env = Env(root)
    subprocess.run([python, "-m", "venv", str(env.root / "venv")], check=True, timeout=300)
    env.run(str(env.bin / "python"), "-m", "pip", "install", "-q", "--no-compile", "--only-binary", ":all:",
            str(wheel))
    return env


@pytest.fixture(scope="module")
def venv(tmp_path_factory, wheel) -> Env:
    return _fresh(tmp_path_factory.mktemp("fresh"), getattr(sys, "_base_executable", sys.executable), wheel)


def test_the_wheel_is_one_abi3_binary_wheel_for_manylinux(wheel):
    """One wheel serves CPython 3.11 and later (PyO3's abi3-py311), its kernel a stable-ABI module."""
    name = wheel.name
    assert name.startswith("mocapflow-0.1.0-cp311-abi3-manylinux_2_") and name.endswith("_x86_64.whl"), name
    with zipfile.ZipFile(wheel) as whl:
        kernels = [n for n in whl.namelist() if n.startswith("mocapflow/_native")]
    assert kernels == ["mocapflow/_native.abi3.so"], kernels


@pytest.mark.parametrize("version", sorted(PYTHONS))
def test_installed_wheel_runs_without_cargo(version, wheel, tmp_path):
    if PYTHONS[version] is None:
        pytest.skip(f"no CPython {version} here (looked at /usr/bin, PATH and pyenv's versions)")
    venv = _fresh(tmp_path, PYTHONS[version], wheel)
    where = venv.python("import sys, mocapflow, mocapflow.native as n; assert n.kernel is not None, 'no kernel'; "
                        "print('%d.%d.%d' % sys.version_info[:3], mocapflow.__file__)").stdout.split()
    assert where[0] == version and where[1].startswith(str(venv.root / "venv")), where
    demo = venv.run(str(venv.bin / "mocapflow"), "demo").stdout
    assert "Compression" in demo
    sample = venv.python(f"from mocapflow import samples; print(samples.path({SAMPLE!r}))").stdout.strip()
    info = venv.run(str(venv.bin / "mocapflow"), "info", sample).stdout
    assert "Markers:   26 (mm)" in info and "Up axis:   Z (from the file)" in info
    shown = venv.python("from mocapflow import io, samples; from mocapflow.display import html, summary_text\n"
                        f"rec = io.read(samples.path({SAMPLE!r}))\n"
                        "h = rec._repr_html_(); assert 'data:image/png;base64,' in h\n"
                        "print(summary_text(rec.markers).splitlines()[0])").stdout
    assert "Markers · 26 markers × 450 frames" in shown
    editor = venv.python("import mocapflow.server, pathlib; "
                         "print((pathlib.Path(mocapflow.server.__file__).parent / 'static' / 'index.html').is_file())")
    assert editor.stdout.strip() == str((REPO / "src/mocapflow/server/static/index.html").is_file())
    # the notebook widget's front end is in the wheel (when built); without anywidget, show() says what to install
    widget = venv.python("import mocapflow, mocapflow.display.widget as w\nfrom mocapflow import io, samples\n"
                         "print((w.STATIC / 'widget.js').is_file())\n"
                         "try:\n    mocapflow.show(io.read(samples.path('bvh/cmu_12_01_walk.bvh')).motion)\n"
                         "except mocapflow.errors.MocapflowError as e:\n    print(e)\n").stdout.splitlines()
    with zipfile.ZipFile(wheel) as whl:
        names = set(whl.namelist())
        packed = whl.getinfo("mocapflow/display/static/widget.js").file_size if WIDGET_JS in names else 0
    built = WIDGET_JS in names
    assert widget[0] == str(built)
    assert widget[1] == 'mocapflow.show needs anywidget: pip install "mocapflow[notebook]"'
    if not built:
        return
    # with the notebook extras: the widget's output and commands, then the example notebooks on this Python
    venv.run(str(venv.bin / "python"), "-m", "pip", "install", "-q", "--no-compile", "--only-binary", ":all:",
             f"{wheel}[notebook,interop]", "ipykernel", "nbclient", "nbformat")
    out = venv.python("import json, mocapflow\nfrom mocapflow import io, samples\n"
                      "w = mocapflow.show(io.read(samples.path('bvh/cmu_12_01_walk.bvh')).motion)\n"
                      "data, _ = w._repr_mimebundle_()\n"
                      "print(json.dumps({'mimes': sorted(data), 'png': data['image/png'][:11], "
                      "'bundle': len(w._code({}, [])[1][0]), 'esm': len(w.get_state()['_esm'])}))")
    shown = json.loads(out.stdout)
    assert shown["mimes"] == ["application/vnd.jupyter.widget-view+json", "image/png", "text/plain"]
    assert shown["png"] == "iVBORw0KGgo"                                   # base64 of a PNG's signature
    assert shown["bundle"] == packed and shown["esm"] < 4000              # the wheel's bundle, by the command
    books = sorted((REPO / "examples" / "notebooks").glob("*.ipynb"))
    ran = venv.python("import sys, nbformat, nbclient\n"
                      f"for path in {[str(b) for b in books]!r}:\n"
                      "    nb = nbformat.read(path, as_version=4)\n"
                      "    nb.cells.append(nbformat.v4.new_code_cell('import sys; print(sys.executable)'))\n"
                      "    nbclient.NotebookClient(nb, timeout=300, startup_timeout=180, kernel_name='python3').execute()\n"
                      "    kernel = nb.cells[-1].outputs[0]['text'].strip()\n"
                      "    print(kernel, len(nbformat.writes(nb)))\n")
    lines = [line.split() for line in ran.stdout.splitlines()]
    assert len(lines) == len(books), lines
    for kernel, size in lines:                               # each ran on this venv's Python; each saved < 1 MB
        assert kernel == str(venv.bin / "python") and int(size) < 1_000_000, (kernel, size)
    assert not list(venv.cwd.iterdir()), "a notebook wrote into its working folder"


@pytest.fixture(scope="module")
def gait_wheel(tmp_path_factory) -> Path:
    given = os.environ.get("MOCAPFLOW_GAIT_WHEEL")
    if given:
        return Path(given)
    src = tmp_path_factory.mktemp("gait_src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(GAIT / name, src / name)
    shutil.copytree(GAIT / "src", src / "src", ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    out = tmp_path_factory.mktemp("gait_wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(src)], check=True,
                   capture_output=True, timeout=600)
    (found,) = out.glob("mocapflow_gait-*.whl")
    return found


def test_the_gait_wheel_is_pure_python_with_its_visualisers(gait_wheel):
    assert gait_wheel.name == "mocapflow_gait-0.1.0-py3-none-any.whl"
    with zipfile.ZipFile(gait_wheel) as whl:
        names = set(whl.namelist())
        entry_points = whl.read("mocapflow_gait-0.1.0.dist-info/entry_points.txt").decode()
    package = GAIT / "src" / "mocapflow_gait"
    sources = {p.relative_to(package.parent).as_posix() for p in package.rglob("*") if p.suffix in (".py", ".js")}
    assert {"mocapflow_gait/web/cycles.js", "mocapflow_gait/web/events.js"} <= sources <= names
    assert "[mocapflow.plugins]\ngait = mocapflow_gait:register" in entry_points
    assert "[mocapflow.commands]\ngait = mocapflow_gait.cli" in entry_points


def test_installed_gait_wheel_is_a_plugin_that_writes_a_report(venv, gait_wheel):
    venv.run(str(venv.bin / "python"), "-m", "pip", "install", "-q", "--no-compile", "--only-binary", ":all:",
             str(gait_wheel))
    listed = venv.run(str(venv.bin / "mocapflow"), "plugins").stdout
    assert "gait  mocapflow-gait 0.1.0  [ok]  (mocapflow_gait:register)" in listed
    nodes = next(line for line in listed.splitlines() if line.strip().startswith("nodes:"))
    assert all(f"gait.{n}" in nodes for n in ("trials", "trial_events", "cycles", "normalise", "session", "report"))
    assert "visualisers: gait.events, gait.cycles" in listed
    web = venv.python("import mocapflow_gait, pathlib; print(pathlib.Path(mocapflow_gait.__file__).parent / 'web')")
    assert web.stdout.strip().startswith(str(venv.root / "venv")) and (Path(web.stdout.strip()) / "cycles.js").is_file()
    sample = venv.python(f"from mocapflow import samples; print(samples.path({SAMPLE!r}))").stdout.strip()
    done = venv.run(str(venv.bin / "mocapflow"), "gait", "report", sample, "--out", "report").stdout
    assert "1 trials, cycles left 1 right 2" in done
    page = (venv.cwd / "report" / "report.html").read_text(encoding="utf-8")
    assert ">Spatiotemporal parameters</h2>" in page and "c3dorg_Eb015pi" in page and "<td>Cadence</td>" in page
    assert (venv.cwd / "report" / "report.pdf").read_bytes()[:5] == b"%PDF-"


@pytest.fixture(scope="module")
def sdist(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sdist")
    subprocess.run([sys.executable, "-m", "maturin", "sdist", "--out", str(out)], cwd=REPO, check=True,
                   capture_output=True, timeout=600)
    (found,) = out.glob("mocapflow-*.tar.gz")
    return found


def test_the_sdist_carries_the_built_editor_and_widget(sdist):
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    assert {"pyproject.toml", "README.md", "build_backend/mocapflow_build.py", "native/Cargo.toml",
            "src/mocapflow/display/loader.js", "src/mocapflow/display/still.py"} <= names
    for built in ("src/mocapflow/display/static/widget.js", "src/mocapflow/display/static/widget.css",
                  "src/mocapflow/server/static/index.html"):
        assert (built in names) == (REPO / built).is_file(), built
    assert not any(n.endswith(".so") or "/target/" in n or "__pycache__" in n for n in names)


def test_sdist_install_without_rust_falls_back_to_numpy(venv, sdist):
    out = venv.run(str(venv.bin / "python"), "-m", "pip", "install", "-v", "--force-reinstall", "--no-deps", str(sdist))
    assert "no Rust toolchain (cargo) on PATH" in out.stdout + out.stderr
    check = venv.python("import warnings; warnings.simplefilter('always')\n"
                        "import mocapflow.native as n, mocapflow.lifting as L, numpy as np\n"
                        "import mocapflow.display.widget as w\n"
                        "assert n.kernel is None\n"
                        "q = np.tile([1.0, 0, 0, 0], (64, 1)); assert np.allclose(L.inverse(L.forward(q)), q)\n"
                        "print(w.LOADER.is_file(), (w.STATIC / 'widget.js').is_file())")
    assert "mocapflow._native (the Rust kernel) is not built: the numpy reference is used" in check.stderr
    assert check.stdout.split() == ["True", str((REPO / "src/mocapflow/display/static/widget.js").is_file())]
    assert "Compression" in venv.run(str(venv.bin / "mocapflow"), "demo").stdout
