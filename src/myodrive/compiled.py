"""Where numba keeps myodrive's compiled kernels (``cache=True``), and when they are stale.

numba's own cache sits beside each source file and is checked against that file alone: a
kernel that calls a compiled law from another module, or reads a constant from one, keeps
running its old machine code after that other module changes. And an installed package may
sit in a folder the user cannot write, where every run would compile again (30-60 s).

So, unless the user has set ``NUMBA_CACHE_DIR`` themselves, myodrive points it at
``$XDG_CACHE_HOME/myodrive/numba/<digest>`` (default ``~/.cache/myodrive/numba/...``), the
digest taken over the sources of every module that imports numba and of every myodrive
module those import, transitively: any change to code or constants a kernel can reach gives
a new, empty cache folder; a change elsewhere (the command line, the loaders) keeps the
compiled kernels. numba reads the variable when it is first imported, so :func:`configure`
runs on ``import myodrive``, before any kernel module imports numba; it reads the package's
sources (a few ms) and never imports numba itself (the command line starts fast). Folders
of older digests are left in place; deleting them is always safe.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping, MutableMapping
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
_IMPORT = re.compile(
    rb"^\s*(?:from\s+(myodrive[\w.]*)\s+import\s+([\w\s,()]+)|import\s+(myodrive[\w.]*))", re.M
)
_USES_NUMBA = re.compile(rb"^\s*(?:import numba|from numba)", re.M)


def _module_file(package_dir: Path, dotted: str) -> Path | None:
    parts = dotted.split(".")[1:]  # drop "myodrive"
    base = package_dir.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def kernel_sources(package_dir: Path) -> dict[Path, bytes]:
    """The modules that import numba and, transitively, the myodrive modules they import:
    path -> source."""
    texts = {path: path.read_bytes() for path in package_dir.rglob("*.py")}
    pending = [path for path, text in texts.items() if _USES_NUMBA.search(text)]
    seen: set[Path] = set()
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen.add(path)
        for match in _IMPORT.finditer(texts.get(path, b"")):
            dotted = (match.group(1) or match.group(3)).decode()
            targets = [dotted]
            if match.group(2):  # "from myodrive.pkg import module" imports a module too
                names = re.findall(r"\w+", match.group(2).decode())
                targets += [f"{dotted}.{name}" for name in names]
            for target in targets:
                file = _module_file(package_dir, target)
                if file is not None and file not in seen:
                    pending.append(file)
    return {path: texts[path] for path in sorted(seen)}


def sources_digest(package_dir: Path) -> str:
    """12 hex digits of SHA-256 over the kernels' sources (relative path and content)."""
    digest = hashlib.sha256()
    for path, text in kernel_sources(package_dir).items():
        digest.update(str(path.relative_to(package_dir)).encode())
        digest.update(b"\0")
        digest.update(text)
    return digest.hexdigest()[:12]


def cache_dir(package_dir: Path, environ: Mapping[str, str]) -> Path | None:
    """The folder numba should cache into, or None to keep the user's own
    ``NUMBA_CACHE_DIR``."""
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    base = environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if Path(base).is_absolute() else Path.home() / ".cache"
    return root / "myodrive" / "numba" / sources_digest(package_dir)


def configure(
    environ: MutableMapping[str, str] = os.environ, package_dir: Path = PACKAGE_DIR
) -> None:
    """Set ``NUMBA_CACHE_DIR`` in ``environ`` to :func:`cache_dir`'s folder, when it can be
    created (otherwise numba keeps its own choice)."""
    folder = cache_dir(package_dir, environ)
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    environ["NUMBA_CACHE_DIR"] = str(folder)
