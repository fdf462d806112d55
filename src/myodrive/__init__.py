"""myodrive: electromyograms to commands for artificial muscles and exoskeletons.

Subpackages: :mod:`myodrive.io` (formats and loaders), :mod:`myodrive.preprocess`
(EMG preprocessing, offline and streaming), :mod:`myodrive.datasets` (built-in data).
"""

from myodrive import compiled

compiled.configure()  # before any kernel module imports numba

from myodrive.errors import MyodriveError  # noqa: E402
from myodrive.recording import Recording, stack  # noqa: E402

__version__ = "0.1.0"
__all__ = ["MyodriveError", "Recording", "__version__", "stack"]
