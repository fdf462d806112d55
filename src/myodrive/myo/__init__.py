"""The myoprocessor of the exoskeleton paper: EMG envelope -> muscle force (exponential
EMG-to-force) -> knee torque from muscle geometry, and its table-based calibration."""
