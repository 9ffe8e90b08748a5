"""The README's Python examples run (each block in a fresh interpreter, in a scratch folder), so that none rots."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_the_readme_has_its_examples():
    assert len(BLOCKS) >= 5


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_a_readme_example_runs(index, tmp_path):
    code = BLOCKS[index]
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"README block {index}:\n{code}\n{result.stderr[-3000:]}"


def test_the_readme_is_a_manual():
    """No run numbers, machine names or dated readings; at most ~200 lines."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 210
    for pattern in (r"\brun \d+", r"\bruns \d+", r"20\d\d-\d\d-\d\d", r"\bsession\b", r"\bVM\b", r"Zen \d", r"EPYC"):
        assert not re.search(pattern, text), pattern


def test_the_package_has_no_lab_notes():
    """Docstrings and comments of the package: no run numbers, sessions or dated readings (docs/log/ holds those)."""
    sources = [*(ROOT / "mompo_sb3").rglob("*.py"), *(ROOT / "envs").glob("*.py"), *(ROOT / "teachers").glob("*.py")]
    for path in sources:
        text = path.read_text()
        for pattern in (r"\bruns? \d+\b", r"20\d\d-\d\d-\d\d", r"\bsession\b", r"\bVM\b"):
            assert not re.search(pattern, text), f"{path.relative_to(ROOT)}: {pattern}"
