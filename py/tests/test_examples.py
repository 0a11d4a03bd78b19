"""Every example script under examples/python runs to completion (exit status 0)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

EXAMPLES = REPO / "examples" / "python"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def test_examples_exist() -> None:
    names = {p.name for p in SCRIPTS}
    assert {"dynamics.py", "controllers.py", "antagonistic_solver.py", "simulate_and_plot.py"} <= names


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_example_runs(script: Path, tmp_path: Path) -> None:
    p = subprocess.run(
        [sys.executable, str(script), str(tmp_path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, f"{script.name} failed:\n{p.stdout}\n{p.stderr}"
    if script.name == "own_robot.py":
        assert (tmp_path / "ur10.mcap").is_file()
    if script.name == "simulate_and_plot.py":
        assert (tmp_path / "elastic-cancel.mcap").is_file()
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return
        assert (tmp_path / "elastic-cancel-link-gravity.png").is_file()
