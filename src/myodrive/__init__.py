"""myodrive: electromyograms to commands for artificial muscles and exoskeletons.

Subpackages: :mod:`myodrive.io` (formats and loaders), :mod:`myodrive.preprocess`
(EMG preprocessing, offline and streaming), :mod:`myodrive.datasets` (built-in data).
"""

from myodrive.errors import MyodriveError
from myodrive.recording import Recording, stack

__version__ = "0.1.0"
__all__ = ["MyodriveError", "Recording", "__version__", "stack"]
