"""A built wheel carries the models and the corpus, and an install of it works away from the checkout.

The wheel is built from a copy of the sources (pip wheel, no build isolation: no downloads). It is
installed with ``--no-deps`` into a fresh virtualenv whose only other path is this interpreter's
site-packages (through a .pth file, so the dependencies need no download, and the checkout's editable
install is not seen); every command then runs from a folder outside the checkout.
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]  # the checkout under test
SOURCES = ("pyproject.toml", "setup.py", "README.md", "toolkit", "models", "corpus")
MAX_WHEEL_MB = 30


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".*"))
        else:
            shutil.copy2(p, src / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                        "-w", str(tmp / "dist")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = (tmp / "dist").glob("aptk-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "aptk-deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("APTK_DATA", "PYTHONPATH")}
    return wheel, env_dir, elsewhere, env


def test_the_wheel_carries_the_models_corpus_and_worlds(installed):
    wheel = installed[0]
    names = set(zipfile.ZipFile(wheel).namelist())
    for must in ("toolkit/_data/models/nlu/behavior.json", "toolkit/_data/models/nlu/behavior.safetensors",
                 "toolkit/_data/models/nlu/parser.json", "toolkit/_data/models/detectors/bank.yaml",
                 "toolkit/_data/corpus/schema.json", "toolkit/sim/worlds/indoor-controlled.yaml",
                 "toolkit/ingest/profiles/husky.yaml"):
        assert must in names, must
    bank_onnx = {n for n in names if n.startswith("toolkit/_data/models/detectors/") and n.endswith(".onnx")}
    assert len(bank_onnx) == len(list((ROOT / "models" / "detectors").glob("*.onnx")))
    assert not any("__pycache__" in n or n.startswith("tests/") or n.startswith("logs/") for n in names)
    assert wheel.stat().st_size < MAX_WHEEL_MB * 1e6, f"wheel is {wheel.stat().st_size / 1e6:.1f} MB"


def test_the_installed_package_finds_its_data_outside_the_checkout(installed):
    _, env_dir, elsewhere, env = installed
    code = (
        "import toolkit, toolkit.resources as r\n"
        "from toolkit.nlu.grounder import Grounder\n"
        "from toolkit.perception.bank import DetectorBank\n"
        "from toolkit.sim.world import load_world\n"
        "pkg = r.package_dir()\n"
        "assert r.NLU_MODELS_DIR.is_relative_to(pkg) and r.CORPUS_DIR.is_relative_to(pkg), (r.NLU_MODELS_DIR, pkg)\n"
        "print(pkg)\n"
        "print(Grounder.load().ground('retrieve the ball inside the box').detectors)\n"
        "print(len(DetectorBank.load().names), load_world('indoor-controlled').name)\n"
    )
    r = subprocess.run([str(env_dir / "bin" / "python"), "-c", code], capture_output=True, text=True, cwd=elsewhere,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    pkg, dets, bank = r.stdout.splitlines()[-3:]
    assert Path(pkg).is_relative_to(env_dir) and not Path(pkg).is_relative_to(ROOT)
    assert "ball" in dets and "box" in dets
    assert bank.endswith("indoor-controlled") and int(bank.split()[0]) >= 20


def test_aptk_data_overrides_the_packaged_models(installed, tmp_path):
    _, env_dir, elsewhere, env = installed
    mine = tmp_path / "mydata" / "models" / "nlu"
    mine.mkdir(parents=True)
    r = subprocess.run([str(env_dir / "bin" / "python"), "-c",
                        "import toolkit.resources as r; print(r.NLU_MODELS_DIR); print(r.DETECTORS_DIR)"],
                       capture_output=True, text=True, cwd=elsewhere, env={**env, "APTK_DATA": str(tmp_path / "mydata")})
    assert r.returncode == 0, r.stderr
    nlu, det = r.stdout.split()
    assert Path(nlu) == mine  # the user's part comes from APTK_DATA
    assert Path(det).is_relative_to(env_dir)  # the rest still from the package


@pytest.mark.slow
def test_aptk_demo_runs_from_the_installed_wheel(installed):
    _, env_dir, elsewhere, env = installed
    r = subprocess.run([str(env_dir / "bin" / "aptk"), "demo", "--out", str(elsewhere / "demo"), "--quiet"],
                       capture_output=True, text=True, cwd=elsewhere, env=env, timeout=1200)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
    for mode in ("AP", "EP"):
        for clock in ("husky-2019", "measured"):
            assert f"{mode} closed loop, {clock} clock: 2/2 tasks" in r.stdout, r.stdout[-3000:]
    assert (elsewhere / "demo" / "results.json").is_file() and (elsewhere / "demo" / "demo.rrd").is_file()
