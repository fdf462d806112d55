"""``--json`` stays valid JSON: what pyedflib's C code prints to standard output is silenced."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyedflib

from myodrive import io
from myodrive.io._common import quiet_stdout
from myodrive.recording import Recording

SRC = Path(__file__).resolve().parents[1] / "src"


def _edf(tmp_path: Path) -> Path:
    rec = Recording(np.random.default_rng(3).normal(size=(2, 3000)), 1000.0, ("a", "b"))
    return io.write(rec, tmp_path / "x.edf")


def test_pyedflib_print_on_a_cut_off_file_is_silenced(tmp_path, capfd):
    path = _edf(tmp_path)
    cut = tmp_path / "cut.edf"
    cut.write_bytes(path.read_bytes()[:-100])
    with quiet_stdout(), contextlib.suppress(OSError):
        pyedflib.EdfReader(str(cut)).close()
    assert "filesize" not in capfd.readouterr().out
    with contextlib.suppress(OSError):
        pyedflib.EdfReader(str(cut)).close()
    assert "filesize" in capfd.readouterr().out


def _info(path: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    command = [sys.executable, "-m", "myodrive", "info", str(path), "--json"]
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)


def test_info_json_on_edf_files_is_valid_json(tmp_path):
    path = _edf(tmp_path)
    done = _info(path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["recordings"][0]["n_samples"] == 3000
    cut = tmp_path / "cut.edf"
    cut.write_bytes(path.read_bytes()[:-100])
    done = _info(cut)
    assert done.returncode == 2 and "cut off" in done.stderr
    assert done.stdout == ""
