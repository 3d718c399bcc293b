"""ruff is the one lint authority for tf_bag and its tests."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_ruff_clean():
    ruff = shutil.which('ruff') or str(Path(sys.executable).parent / 'ruff')
    if not Path(ruff).exists():
        pytest.skip('ruff not installed')
    result = subprocess.run([ruff, 'check', '--line-length', '110', str(ROOT / 'src' / 'tf_bag'),
                             str(ROOT / 'test' / 'bag'), str(ROOT / 'benchmarks' / 'bench_recorder.py')],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
