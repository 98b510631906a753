"""pytest set-up for the r2r package: the package and the CLI come from the release build
(R2R_BUILD_DIR, default build/release), so the tests compare Python against the very `r2r` binary."""
import os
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


@pytest.fixture(scope="session")
def cli():
    path = os.path.join(BUILD, "r2r")
    if not os.path.exists(path):
        pytest.fail("the r2r CLI is not built at %s" % path)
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
