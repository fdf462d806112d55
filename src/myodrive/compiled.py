"""Where numba keeps myodrive's compiled kernels (``cache=True``).

numba writes its cache into ``__pycache__`` beside each source file. An installed package
may sit in a folder the user cannot write (a system or read-only site-packages); the
kernels would then be compiled again on every run (30-60 s). So, unless the user has set
``NUMBA_CACHE_DIR`` themselves, myodrive points it at ``$XDG_CACHE_HOME/myodrive/numba``
(default ``~/.cache/myodrive/numba``) when its package folder is not writable. numba reads
the variable when it is first imported, so :func:`configure` runs on ``import myodrive``,
before any kernel module imports numba; it only reads the environment and asks the
file system one question (no numba import: the command line starts fast).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def cache_dir(package_dir: Path, environ: Mapping[str, str]) -> Path | None:
    """The folder numba should cache into, or None to keep numba's choice: the user's own
    ``NUMBA_CACHE_DIR``, or beside the sources when ``package_dir`` is writable."""
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    if os.access(package_dir, os.W_OK):
        return None
    base = environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if Path(base).is_absolute() else Path.home() / ".cache"
    return root / "myodrive" / "numba"


def configure(
    environ: MutableMapping[str, str] = os.environ, package_dir: Path = PACKAGE_DIR
) -> None:
    """Set ``NUMBA_CACHE_DIR`` in ``environ`` if :func:`cache_dir` asks for a folder."""
    folder = cache_dir(package_dir, environ)
    if folder is not None:
        environ["NUMBA_CACHE_DIR"] = str(folder)
