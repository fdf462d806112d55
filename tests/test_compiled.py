"""Where the compiled kernels are cached: beside the sources, or in the user's cache folder
when the package folder cannot be written (an installed, read-only package)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import myodrive
from myodrive import compiled

SRC = str(Path(myodrive.__file__).resolve().parents[1])


def test_a_read_only_package_folder_caches_in_the_user_cache(tmp_path):
    package = tmp_path / "site-packages" / "myodrive"
    package.mkdir(parents=True)
    package.chmod(0o555)
    try:
        if os.access(package, os.W_OK):
            pytest.skip("a privileged user can write a read-only folder")
        environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
        expected = tmp_path / "cache" / "myodrive" / "numba"
        assert compiled.cache_dir(package, environ) == expected
        compiled.configure(environ, package)
        assert environ["NUMBA_CACHE_DIR"] == str(expected)
    finally:
        package.chmod(0o755)


def test_the_users_choice_and_a_writable_folder_are_left_alone(tmp_path, monkeypatch):
    assert compiled.cache_dir(tmp_path, {}) is None  # writable: numba's default
    environ = {"NUMBA_CACHE_DIR": "/somewhere"}
    compiled.configure(environ, tmp_path / "absent")
    assert environ == {"NUMBA_CACHE_DIR": "/somewhere"}
    monkeypatch.setenv("HOME", str(tmp_path))
    unwritable = tmp_path / "absent"  # os.access is False for a missing folder
    assert compiled.cache_dir(unwritable, {}) == tmp_path / ".cache" / "myodrive" / "numba"
    relative = {"XDG_CACHE_HOME": "relative/cache"}  # not absolute: ignored, as XDG says
    assert compiled.cache_dir(unwritable, relative) == tmp_path / ".cache" / "myodrive" / "numba"


PROBE = """
import json, os, sys
from pathlib import Path
if sys.argv[1] == "read-only":
    real = os.access
    def access(path, mode, **kw):
        if mode == os.W_OK and Path(path).name == "myodrive":
            return False
        return real(path, mode, **kw)
    os.access = access
import myodrive
from myodrive.adc import quantise
quantise(0.3, 0.1, -1.0, 1.0)
import numba
print(json.dumps({"env": os.environ.get("NUMBA_CACHE_DIR"), "numba": numba.config.CACHE_DIR}))
"""


@pytest.mark.parametrize("folder", ["read-only", "writable"])
def test_a_fresh_process_caches_its_kernels_where_the_folder_allows(tmp_path, folder):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=SRC, XDG_CACHE_HOME=str(tmp_path))
    done = subprocess.run(
        [sys.executable, "-c", PROBE, folder], env=env, capture_output=True, text=True, check=True
    )
    seen = json.loads(done.stdout)
    user_cache = tmp_path / "myodrive" / "numba"
    if folder == "read-only":
        assert seen == {"env": str(user_cache), "numba": str(user_cache)}
        assert any(user_cache.rglob("adc.quantise-*.nbi"))  # the kernel was cached there
    else:
        assert seen["env"] is None and not user_cache.exists()
