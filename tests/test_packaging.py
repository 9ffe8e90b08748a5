"""The wheel as a user installs it: every subpackage, the shipped teachers with their cards, the Zoo's YAML."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    (path,) = out.glob("mompo_sb3-*.whl")
    return path


def test_the_wheel_holds_every_package_and_the_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in ("mompo_sb3", "mompo_sb3/experiments", "mompo_envs", "mompo_teachers"):
        assert f"{package}/__init__.py" in names, package
    sources = {p.relative_to(ROOT / "mompo_sb3").as_posix() for p in (ROOT / "mompo_sb3").rglob("*.py")}
    assert {f"mompo_sb3/{s}" for s in sources} <= names  # no module left behind
    for card in (ROOT / "teachers" / "zoo").glob("*.json"):
        assert f"mompo_teachers/zoo/{card.name}" in names
        assert f"mompo_teachers/zoo/{card.stem}.zip" in names
    assert "mompo_sb3/zoo_hyperparams/mompo.yml" in names


def test_the_installed_wheel_runs_without_the_source_tree(wheel, tmp_path):
    """A fresh venv with the wheel (its dependencies taken from this environment's site-packages, on the path
    as a plain folder, so that this checkout's editable install is not): the experiments' CLI, the Zoo's entry
    point and every shipped teacher, run from a folder outside the checkout."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    purelib = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()  # fmt: skip
    deps = {sysconfig.get_paths()["purelib"], *site.getsitepackages()}
    (Path(purelib) / "deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True, text=True, timeout=300)  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    work = tmp_path / "elsewhere"
    work.mkdir()

    def run(*args: str) -> str:
        proc = subprocess.run([str(python), *args], cwd=work, env=env, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    where = run("-c", "import mompo_sb3, mompo_envs, mompo_teachers; print(mompo_sb3.__file__, mompo_teachers.__file__)")
    assert str(ROOT) not in where and str(venv) in where
    assert "point_mass-composition" in run("-m", "mompo_sb3.experiments", "list")
    assert "usage" in run("-m", "mompo_sb3.zoo", "--help").lower()
    loaded = run("-c", "import mompo_teachers\n"
                       "from mompo_sb3 import Teacher\n"
                       "for name in mompo_teachers.available():\n"
                       "    t = Teacher.load(mompo_teachers.path(name))\n"
                       "    card = mompo_teachers.info(name)\n"
                       "    print(name, t.action_space.shape, card['env_id'])")  # fmt: skip
    shipped = sorted(p.stem for p in (ROOT / "teachers" / "zoo").glob("*.zip"))
    assert sorted(line.split()[0] for line in loaded.splitlines()) == shipped
