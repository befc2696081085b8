"""The package works from a built wheel, run from another folder: no checkout assumed."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (whl,) = out.glob("rhex_mj-*.whl")
    return whl


def test_wheel_carries_the_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("rhex_mj/data/assets/rhex.xml", "rhex_mj/data/assets/scene.xml",
                   "rhex_mj/data/assets/meshes/c_leg.stl", "rhex_mj/data/missions/ground.toml",
                   "rhex_mj/missions/registry.py"):
        assert needed in names
    assert not any(n.startswith(("tests/", "assets/", "missions/")) for n in names)


def test_ground_mission_runs_from_the_installed_wheel(wheel, tmp_path):
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    probe = subprocess.run([sys.executable, "-c", "import rhex_mj, rhex_mj.paths as p; print(rhex_mj.__file__); print(p.ASSETS_DIR)"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, timeout=60)
    module_file, assets = probe.stdout.split()
    assert module_file.startswith(str(site)) and assets.startswith(str(site))
    proc = subprocess.run([sys.executable, "-m", "rhex_mj.mission", "ground", "--seconds", "2", "--json", "s.json", "--quiet"],
                          cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((elsewhere / "s.json").read_text())
    assert summary["mission"] == "ground" and summary["steps"] == 2000
