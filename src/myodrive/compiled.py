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
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
_USES_NUMBA = re.compile(rb"^\s*(?:import numba|from numba)", re.M)
_IMPORT = re.compile(rb"^[ \t]*import[ \t]+(myodrive(?:\.\w+)*)", re.M)
_FROM_IMPORT = re.compile(
    rb"^[ \t]*from[ \t]+(myodrive(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M
)


def _module_file(package_dir: Path, dotted: str) -> Path | None:
    parts = dotted.split(".")[1:]  # drop "myodrive"
    base = package_dir.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(text: bytes) -> list[str]:
    """Dotted names of the myodrive modules a source imports (``from myodrive.x import y``
    gives ``myodrive.x`` and ``myodrive.x.y``, which may be a module). The imported names
    run to the end of the line, or to the closing parenthesis."""
    names = [m.group(1).decode() for m in _IMPORT.finditer(text)]
    for match in _FROM_IMPORT.finditer(text):
        module = match.group(1).decode()
        names.append(module)
        # every word may name a submodule; the others ("as", names) match no file
        words = re.findall(r"\w+", match.group(2).decode())
        names += [f"{module}.{word}" for word in words]
    return names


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
        for dotted in _imports(texts.get(path, b"")):
            file = _module_file(package_dir, dotted)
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
    if Path(base).is_absolute():
        root = Path(base)
    else:
        try:
            root = Path.home() / ".cache"
        except RuntimeError:  # no home folder known: numba's own choice
            return None
    return root / "myodrive" / "numba" / sources_digest(package_dir)


def configure(
    environ: MutableMapping[str, str] | None = None, package_dir: Path = PACKAGE_DIR
) -> None:
    """Set ``NUMBA_CACHE_DIR`` in ``environ`` (the process's environment by default) to
    :func:`cache_dir`'s folder, when it can be created; otherwise numba keeps its choice.
    In the process's environment nothing is set once numba has been imported (it has read
    its settings then)."""
    if environ is None:
        if "numba" in sys.modules:
            return
        environ = os.environ
    folder = cache_dir(package_dir, environ)
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    environ["NUMBA_CACHE_DIR"] = str(folder)
