"""The built-in sample recording: a synthetic seated leg extension.

Five extensions of the knee from 90 deg flexion to 10 deg over 10 s. During each
extension the quadriceps (``RF``, rectus femoris) fires a burst and the hamstrings
(``ST``, semitendinosus) co-contract weakly; during the return the hamstrings burst.
Surface EMG is modelled as Gaussian noise band-limited to 20-450 Hz (the band of surface
EMG; Merletti & Parker, *Electromyography*, Wiley 2004, ch. 4) amplitude-modulated by
the activation, with 5 uV of recording noise; amplitudes of about 0.1-0.3 mV are
typical of thigh muscles at moderate effort. The knee angle is sampled at 50 Hz, as the
UCI data set's goniometer is, so the sample has two rate groups.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from myodrive.recording import Recording

SEED = 20_061_314
EMG_RATE_HZ = 1000.0
ANGLE_RATE_HZ = 50.0
DURATION_S = 10.0
N_REPETITIONS = 5


def _knee_angle_deg(t: np.ndarray) -> np.ndarray:
    """Knee flexion [deg]: 90 at rest (seated), 10 at full extension, raised-cosine moves."""
    period = DURATION_S / N_REPETITIONS
    phase = (t % period) / period
    return 50.0 + 40.0 * np.cos(2.0 * np.pi * phase)


def sample_emg() -> list[Recording]:
    """The sample: ``emg`` (RF, ST [mV] at 1000 Hz) and ``goniometer`` (FX [deg] at 50 Hz)."""
    rng = np.random.default_rng(SEED)
    n = round(DURATION_S * EMG_RATE_HZ)
    t = np.arange(n) / EMG_RATE_HZ
    angle = _knee_angle_deg(t)
    velocity = np.gradient(angle, t)
    extending = np.clip(-velocity / 126.0, 0.0, 1.0)  # 126 deg/s = peak extension speed
    flexing = np.clip(velocity / 126.0, 0.0, 1.0)
    activation_rf = 0.05 + 0.95 * extending
    activation_st = 0.05 + 0.25 * extending + 0.6 * flexing
    band = signal.butter(4, (20.0, 450.0), btype="bandpass", fs=EMG_RATE_HZ, output="sos")
    carriers = signal.sosfilt(band, rng.standard_normal((2, n)), axis=-1)
    carriers /= carriers.std(axis=1, keepdims=True)
    emg = np.vstack([0.3 * activation_rf, 0.2 * activation_st]) * carriers
    emg += 0.005 * rng.standard_normal(emg.shape)
    m = round(DURATION_S * ANGLE_RATE_HZ)
    angle_native = _knee_angle_deg(np.arange(m) / ANGLE_RATE_HZ) + 0.2 * rng.standard_normal(m)
    meta = {"source": "myodrive built-in synthetic sample", "seed": SEED}
    return [
        Recording(emg, EMG_RATE_HZ, ("RF", "ST"), ("mV", "mV"), name="emg", metadata=meta),
        Recording(angle_native, ANGLE_RATE_HZ, ("FX",), ("deg",), name="goniometer", metadata=meta),
    ]
