"""Built-in cockroach data (``builtin:cockroach-ctr``): levator and depressor EMG of the
coxa-trochanter (CTr) joint at 10 kHz and the CTr angle from 250 Hz video, for 7+ steps of
restrained walking of *Blaberus discoidalis* on an oiled plate.

No public recording of this preparation exists, so it is generated, seeded and bit for bit
reproducible. The physiology behind each choice:

- **Stepping.** 7 steps in about 3 s of animal time (2.3 Hz), as in the insect paper's data
  ([rutter-insect], §II.A). Slow walking with a duty factor of about 0.6
  (stance 60 % of the cycle; Watson & Ritzmann 1998, J Comp Physiol A 182:11-22); each step's
  period varies by 4 % (s.d.), the step-to-step variability of slow walking.
- **Depressor (Ds).** In slow walking the trochanteral depressor is driven by one slow
  excitatory motor neuron, Ds ([rutter-insect], §II.C; Pearson & Iles 1971, J Exp Biol 54:215-232);
  it fires through stance at 100-280 Hz, rising at stance onset and falling before lift-off
  (Watson & Ritzmann 1998). Its spikes are the large units of the depressor channel.
- **Levator.** Several levator motor neurons fire during swing (Pearson & Iles 1970, J Exp
  Biol 52:139-165); modelled as 3 units of different sizes firing at 80-200 Hz.
- **Action potentials.** Extracellular muscle potentials are biphasic, about 1-2 ms long;
  a difference-of-Gaussians waveform (first phase positive, second negative, 60 % of it)
  with 8 % amplitude jitter per spike.
- **Crosstalk.** Each electrode picks up 12 % of the antagonist's activity, low-pass
  filtered by the tissue (2nd-order, 1 kHz) — the crosstalk [rutter-insect]'s discussion blames for
  the "noise" before bursts.
- **Pre-burst episodes.** In 70 % of the steps a low-level episode of small units (12 % of a
  Ds spike) at about 60 Hz precedes the depressor burst by 40-120 ms, "noise in the signal
  either from crosstalk with the levator EMG or some other neuronal activity"
  ([rutter-insect], §IV).
- **Recording noise.** 15 uV (r.m.s.) white amplifier noise and 8 uV of 60 Hz mains hum
  (a North-American laboratory).
- **Joint angle.** Insect legs are light: passive elastic and viscous forces dominate their
  inertia (Hooper et al. 2009, J Neurosci 29:4109-4119), so the CTr angle follows a
  first-order, inertia-free model driven by the two muscles: each muscle's activation is
  its spike train through a second-order twitch filter (time constants 8 and 30 ms, slow
  insect muscle; Ahn & Full 2002, J Exp Biol 205:379-389 for cockroach leg muscle
  kinetics), the depressor extends the joint and the levator flexes it against a passive
  spring toward a rest angle, with a viscous time constant of 40 ms. The model's output is
  mapped affinely onto the 28-104 deg range [rutter-insect] reports for the animal (180 deg =
  coxa and femur in line). The video is sampled at 250 Hz with 0.8 deg of digitising noise
  (s.d.) and quantised to 0.1 deg.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from scipy import signal

from myodrive.recording import Recording

SEED = 20_070_415
EMG_RATE_HZ = 10_000.0
VIDEO_RATE_HZ = 250.0
N_STEPS = 9  # 7 whole steps are kept after trimming; the extra give room at both ends
MEAN_PERIOD_S = 3.0 / 7.0
DUTY_FACTOR = 0.6
ANGLE_RANGE_DEG = (28.0, 104.0)


def _action_potential(fs: float) -> np.ndarray:
    """Biphasic unit waveform (peak 1), about 1.6 ms long at ``fs`` [Hz]."""
    t = np.arange(round(0.0024 * fs)) / fs - 0.0008
    wave = np.exp(-0.5 * (t / 0.00022) ** 2) - 0.6 * np.exp(-0.5 * ((t - 0.0006) / 0.00030) ** 2)
    return np.asarray(wave / wave.max())


def _spike_train(
    rng: np.random.Generator,
    start: float,
    stop: float,
    rate_hz: Callable[[float], float],
    cv: float = 0.25,
) -> list[float]:
    """Spike times [s] of a gamma renewal process whose rate follows ``rate_hz(phase)``."""
    times: list[float] = []
    t = start
    shape = 1.0 / cv**2
    while True:
        phase = (t - start) / (stop - start)
        rate = max(float(rate_hz(min(max(phase, 0.0), 1.0))), 1.0)
        t += rng.gamma(shape, 1.0 / (rate * shape))
        if t >= stop:
            return times
        times.append(t)


def _levator_rate(phase: float, scale: float) -> float:
    """Levator unit rate [Hz] over the swing phase (0..1): 80-200 Hz, times ``scale``."""
    return float(scale * (80 + 120 * np.sin(np.pi * phase)))


def _add_spikes(
    target: np.ndarray,
    times: list[float],
    amplitude: float,
    wave: np.ndarray,
    rng: np.random.Generator,
    fs: float,
) -> None:
    for time in times:
        k = round(time * fs)
        if 0 <= k < target.size - wave.size:
            target[k : k + wave.size] += amplitude * (1 + 0.08 * rng.standard_normal()) * wave


def _activation(spike_times: list[float], n: int, fs: float) -> np.ndarray:
    """Twitch-filtered spike train: 2nd-order with 8 and 30 ms time constants."""
    train = np.zeros(n)
    idx = np.round(np.asarray(spike_times) * fs).astype(int)
    np.add.at(train, idx[(idx >= 0) & (idx < n)], 1.0)
    for tau in (0.008, 0.030):
        a = np.exp(-1.0 / (tau * fs))
        train = signal.lfilter([1 - a], [1, -a], train)
    return train


def cockroach_ctr() -> list[Recording]:
    """The data set: ``emg`` (levator, depressor [mV] at 10 kHz) and ``angle`` (CTr [deg]
    at 250 Hz), with the true spike times in ``metadata["spike_times_s"]``."""
    rng = np.random.default_rng(SEED)
    periods = MEAN_PERIOD_S * (1 + 0.04 * rng.standard_normal(N_STEPS))
    starts = np.concatenate([[0.08], 0.08 + np.cumsum(periods)])
    duration = starts[-1] + 0.08
    n = round(duration * EMG_RATE_HZ)
    wave = _action_potential(EMG_RATE_HZ)
    levator = np.zeros(n)
    depressor = np.zeros(n)
    spikes: dict[str, list[float]] = {"depressor": [], "levator": [], "pre_burst": []}
    levator_units = [(0.55, 1.0), (0.35, 0.8), (0.22, 0.6)]  # (amplitude mV, rate scale)
    for k in range(N_STEPS):
        swing_end = starts[k] + (1 - DUTY_FACTOR) * periods[k]
        stance_end = starts[k + 1]
        for amplitude, scale in levator_units:
            times = _spike_train(
                rng,
                starts[k] + 0.01,
                swing_end - 0.02,
                partial(_levator_rate, scale=scale),
            )
            _add_spikes(levator, times, amplitude, wave, rng, EMG_RATE_HZ)
            spikes["levator"] += times
        ds = _spike_train(
            rng,
            swing_end - 0.01,
            stance_end - 0.03,
            lambda ph: 100 + 180 * np.sin(np.pi * min(1.0, 1.3 * ph)) ** 0.7,
        )
        _add_spikes(depressor, ds, 1.0, wave, rng, EMG_RATE_HZ)
        spikes["depressor"] += ds
        if rng.random() < 0.7:
            lead = rng.uniform(0.04, 0.12)
            pre = _spike_train(
                rng, swing_end - 0.01 - lead, swing_end - 0.012, lambda ph: 60.0, cv=0.5
            )
            _add_spikes(depressor, pre, 0.12, wave, rng, EMG_RATE_HZ)
            spikes["pre_burst"] += pre
    tissue = signal.butter(2, 1000.0, fs=EMG_RATE_HZ, output="sos")
    lev_x = signal.sosfilt(tissue, levator)
    dep_x = signal.sosfilt(tissue, depressor)
    t = np.arange(n) / EMG_RATE_HZ
    hum = 0.008 * np.sin(2 * np.pi * 60.0 * t + rng.uniform(0, 2 * np.pi))
    emg = np.vstack([levator + 0.12 * dep_x, depressor + 0.12 * lev_x])
    emg += hum + 0.015 * rng.standard_normal((2, n))
    angle = _joint_angle(spikes, n)
    video_t = np.arange(round(duration * VIDEO_RATE_HZ)) / VIDEO_RATE_HZ
    video = np.interp(video_t, t, angle) + 0.8 * rng.standard_normal(video_t.size)
    video = np.round(video, 1)
    meta = {
        "source": "myodrive synthetic cockroach CTr data (see myodrive.datasets.cockroach)",
        "seed": SEED,
        "species": "Blaberus discoidalis",
        "step_starts_s": [float(s) for s in starts],
        "spike_times_s": {key: [float(x) for x in sorted(v)] for key, v in spikes.items()},
    }
    return [
        Recording(
            emg, EMG_RATE_HZ, ("levator", "depressor"), ("mV", "mV"), name="emg", metadata=meta
        ),
        Recording(video, VIDEO_RATE_HZ, ("CTr",), ("deg",), name="angle", metadata=meta),
    ]


def _joint_angle(spikes: dict[str, list[float]], n: int) -> np.ndarray:
    """Inertia-free CTr model: c dθ/dt = g_d a_d - g_l a_l - k (θ - θ_rest), then mapped to
    28-104 deg. Units of the model are arbitrary before the affine map."""
    fs = EMG_RATE_HZ
    a_dep = _activation(spikes["depressor"], n, fs)
    a_lev = _activation(spikes["levator"], n, fs)
    drive = a_dep / max(a_dep.max(), 1e-12) - 0.9 * a_lev / max(a_lev.max(), 1e-12)
    tau = 0.040  # viscous / elastic time constant [s]
    a = np.exp(-1.0 / (tau * fs))
    theta = signal.lfilter([1 - a], [1, -a], drive)
    low, high = np.percentile(theta, [0.5, 99.5])
    unit = np.clip((theta - low) / (high - low), 0.0, 1.0)
    smooth = 0.5 - 0.5 * np.cos(np.pi * unit)  # soft approach to the joint's limits
    lo, hi = ANGLE_RANGE_DEG
    return np.asarray(lo + (hi - lo) * smooth)
