"""A wheel that installs anywhere: built with maturin (reusing target/), installed into a
fresh virtualenv outside the checkout, it finds its own scenarios and runs `egm mission`
and `egm slam` from there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def run(cmd, cwd, env=None, timeout=600):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{cmd}: {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return r.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    maturin = shutil.which("maturin")
    if maturin is None:
        pytest.skip("building the wheel needs maturin (requirements-dev.txt)")
    tmp = tmp_path_factory.mktemp("wheel")
    run([maturin, "build", "--release", "--quiet", "--out", str(tmp / "dist")], cwd=REPO)
    (wheel,) = (tmp / "dist").glob("egm-*.whl")
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    # The wheel alone (no index: offline); its dependencies (numpy, matplotlib) from this
    # environment, appended after the new environment's own site-packages.
    run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)], tmp)
    site = run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp)
    deps = Path(np.__file__).resolve().parents[1]
    (Path(site.strip()) / "egm_test_deps.pth").write_text(f"{deps}\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{env_dir / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return tmp, env_dir, env


def test_the_installed_package_is_the_wheels_and_has_its_scenarios(installed):
    tmp, env_dir, env = installed
    code = (
        "import egm_py, egm_py.sim as s; print(egm_py.__file__);"
        " print(s.scenario_path('simple').resolve())"
    )
    out = run([str(env_dir / "bin" / "python"), "-c", code], tmp, env).split()
    assert all(Path(p).is_relative_to(env_dir) for p in out), (out, env_dir)
    assert Path(out[1]).is_file() and sys.prefix != str(env_dir)


def test_egm_mission_and_slam_run_from_the_installed_wheel(installed):
    tmp, env_dir, env = installed
    egm = str(env_dir / "bin" / "egm")
    args = ["mission", "--scenario", "simple", "--waypoints", "1", "--particles", "5"]
    run([egm, *args, "--amcl-particles", "200", "--no-record", "--out", "m"], tmp, env)
    assert (tmp / "m" / "segments.csv").read_text().count("\n") == 3  # header + 2 phases
    assert (tmp / "m" / "map.yaml").is_file()
    lines = "".join(
        f"FLASER 20 {' '.join(['3.0'] * 20)} {0.02 * i} 0 0 {0.02 * i} 0 0 {0.1 * i} h {0.1 * i}\n"
        for i in range(40)
    )
    (tmp / "walk.clf").write_text(lines)
    run([egm, "slam", "walk.clf", "--particles", "5", "--out", "s"], tmp, env)
    assert (tmp / "s" / "map.pgm").stat().st_size > 0
