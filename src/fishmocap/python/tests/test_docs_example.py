"""docs/python.md's example runs as written: its ```python blocks, in order,
in a fresh folder with the fishmocap binary on PATH and matplotlib's Agg
backend; it must write its trajectory plot."""
import os
import re
import subprocess
import sys

import fishmocap
from conftest import BINARY, SOURCE_DIR


def test_the_example_runs(tmp_path):
    with open(os.path.join(SOURCE_DIR, "docs", "python.md")) as file:
        blocks = re.findall(r"```python\n(.*?)```", file.read(), flags=re.S)
    assert len(blocks) >= 3
    script = tmp_path / "example.py"
    script.write_text("\n".join(blocks))
    package_parent = os.path.dirname(os.path.dirname(os.path.abspath(fishmocap.__file__)))
    environment = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=package_parent)
    if os.path.dirname(BINARY):
        environment["PATH"] = os.path.dirname(os.path.abspath(BINARY)) + os.pathsep + environment["PATH"]
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=environment, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    assert "root position error" in result.stdout
    assert (tmp_path / "trajectory.png").stat().st_size > 10000
