"""pytest set-up for the r2r package: the package and the CLI come from the release build
(R2R_BUILD_DIR, default build/release), so the tests compare Python against the very `r2r` binary.

The CLI is, in this order: $R2R_CLI (a path, or a name looked up on PATH) if set; <build>/r2r; and,
only when R2R_BUILD_DIR is not set (an installed package, say), the `r2r` on PATH. A fixture that
finds none fails naming every place it looked."""
import os
import shutil
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.path.abspath(os.environ.get("R2R_BUILD_DIR", os.path.join(ROOT, "build", "release")))
PKG = os.path.join(BUILD, "python")
if PKG not in sys.path:
    sys.path.insert(0, PKG)
# Dask worker processes import r2r (and the test modules, for Python controller factories) through
# the environment.
HERE = os.path.dirname(os.path.abspath(__file__))
for _p in (HERE, PKG):
    if _p not in os.environ.get("PYTHONPATH", "").split(os.pathsep):
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (_p, os.environ.get("PYTHONPATH")) if p)


@pytest.fixture(scope="session")
def root():
    return ROOT


def _executable(path):
    return os.path.isfile(path) and os.access(path, os.X_OK)


def find_cli(environ=None):
    """(path, None) of the r2r CLI, or (None, message naming every place looked at)."""
    environ = os.environ if environ is None else environ
    explicit = environ.get("R2R_CLI")
    if explicit:
        # An explicit choice is the only candidate: a wrong R2R_CLI must not fall back silently.
        path = explicit if os.sep in explicit else shutil.which(explicit, path=environ.get("PATH"))
        if path and _executable(path):
            return os.path.abspath(path), None
        return None, "R2R_CLI=%r is not an executable file%s" % (
            explicit, "" if os.sep in explicit else " (nor a program on PATH)")
    build = os.path.abspath(environ.get("R2R_BUILD_DIR", os.path.join(ROOT, "build", "release")))
    looked = [os.path.join(build, "r2r") + (" (R2R_BUILD_DIR)" if "R2R_BUILD_DIR" in environ else
                                             " (the default build directory; set R2R_BUILD_DIR for another)")]
    if _executable(os.path.join(build, "r2r")):
        return os.path.join(build, "r2r"), None
    if "R2R_BUILD_DIR" not in environ:
        on_path = shutil.which("r2r", path=environ.get("PATH"))
        if on_path and _executable(on_path):
            return os.path.abspath(on_path), None
        looked.append("`r2r` on PATH=%r" % environ.get("PATH", ""))
    return None, "the r2r CLI was not found; looked for: " + "; ".join(looked) + \
        ". Build it (cmake --build build/release --target r2r) or set R2R_CLI to its path"


@pytest.fixture(scope="session")
def cli():
    path, why = find_cli()
    if path is None:
        pytest.fail(why)
    return path


@pytest.fixture(scope="session")
def scenario_file(root):
    return os.path.join(root, "scenarios", "paper-tension-step.toml")


@pytest.fixture()
def short_scenario_file(tmp_path, root):
    """The tension-step scenario cut to 0.8 s (the event at 0.5 s stays inside)."""
    with open(os.path.join(root, "scenarios", "paper-tension-step.toml"), encoding="utf-8") as f:
        text = f.read()
    assert "duration = 3.0" in text
    path = tmp_path / "short.toml"
    path.write_text(text.replace("duration = 3.0", "duration = 0.8"), encoding="utf-8")
    return str(path)
