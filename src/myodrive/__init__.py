"""myodrive: electromyograms to commands for artificial muscles and exoskeletons.

Subpackages: :mod:`myodrive.io` (formats and loaders), :mod:`myodrive.preprocess`
(EMG preprocessing, offline and streaming), :mod:`myodrive.datasets` (built-in data).

:class:`Recording` and :func:`stack` are imported on first use, so that importing the
package (and starting the command line) does not load numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from myodrive import compiled

compiled.configure()  # before any kernel module imports numba

from myodrive.errors import MyodriveError  # noqa: E402

if TYPE_CHECKING:
    from myodrive.recording import Recording, stack

__version__ = "0.1.0"
__all__ = ["MyodriveError", "Recording", "__version__", "stack"]


def __getattr__(name: str) -> Any:
    if name in ("Recording", "stack"):
        from myodrive import recording

        return getattr(recording, name)
    raise AttributeError(f"module 'myodrive' has no attribute {name!r}")
