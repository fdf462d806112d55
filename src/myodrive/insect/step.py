"""One physics step of every lane, compiled and branch-free so it vectorises: valves open
for the fractions of the step their plans give, ISO 6358 flows, BPA pressure (capacitance
with rectified inflow) and Tondu-Lopez force, joint mechanics with rigid stops. The laws
themselves are the functions of :mod:`myodrive.insect.physics`, which the tests check."""

from __future__ import annotations

import numba
import numpy as np

from myodrive.insect.layout import (
    LANES,
    R_A,
    R_AREA,
    R_ARM,
    R_B,
    R_BT,
    R_C,
    R_COS2,
    R_EMIN,
    R_FRIC,
    R_FSMOOTH,
    R_I,
    R_K,
    R_L0,
    R_N,
    R_PATM,
    R_PSUP,
    R_QEX,
    R_QIN,
    R_RIPPLE,
    R_RT,
    R_THMAX,
    R_THMIN,
    R_V0,
    R_VDEAD,
    W_START_OPEN,
    W_SUPPLY,
    W_TOGGLE1,
    W_TOGGLE2,
    X_OM,
    X_P,
    X_TH,
)
from myodrive.insect.physics import bpa_force, bpa_volume, bpa_volume_slope, orifice_mass_flow
from myodrive.insect.valves import open_fraction


@numba.njit(cache=True, error_model="numpy")
def _fraction(W, lane, valve, j):
    """Open fraction of a valve over physics step j of the tick, from its plan."""
    return open_fraction(
        W[(W_START_OPEN + valve) * LANES + lane],
        W[(W_TOGGLE1 + valve) * LANES + lane],
        W[(W_TOGGLE2 + valve) * LANES + lane],
        float(j),
    )


@numba.njit(cache=True, error_model="numpy")
def _pressure(p, v_in, v_ex, eps, eps_rate, supply, c):
    """One BPA over one step with its valves open for the fractions ``v_in``, ``v_ex`` of
    it: capacitance with rectified inflow,
    dp/dt = n (R T mdot - p dV/dt) / V, V from the braid geometry (:func:`bpa_volume`) plus
    the dead volume; ``c`` the hoisted constants. Returns p [Pa abs]."""
    volume = bpa_volume(eps, c[0], c[14], c[1]) + c[2]
    dvolume = bpa_volume_slope(eps, c[0], c[14], c[1]) * eps_rate
    flow = v_in * orifice_mass_flow(supply, p, c[3], c[5], c[6])
    flow -= v_ex * orifice_mass_flow(p, c[8], c[4], c[5], c[6])
    p_new = p + c[7] * (c[9] * flow - p * dvolume) / volume
    # an open inlet cannot fill past its source, nor an open exhaust empty below atmosphere
    filling = (v_in > 0.0) * (p <= supply) * 1.0
    p_new += filling * (min(p_new, supply) - p_new)
    venting = (v_ex > 0.0) * (p >= c[8]) * 1.0
    p_new += venting * (max(p_new, c[8]) - p_new)
    # relief valve at the supply's maximum, anti-vacuum check valve at atmosphere
    return min(max(p_new, c[8]), c[10])


@numba.njit(cache=True, error_model="numpy")
def _bpa_force(p, eps, c):
    """:func:`bpa_force` at absolute pressure p [Pa] with the hoisted constants."""
    return bpa_force(p - c[8], eps, c[11], c[12], c[14], c[13])


@numba.njit(cache=True, error_model="numpy")
def constants(robot, dt):
    """The constants the physics step reads, gathered once per run."""
    c = np.zeros(24)
    c[0] = robot[R_V0]
    c[1] = robot[R_COS2]
    c[2] = robot[R_VDEAD]
    c[3] = robot[R_QIN]
    c[4] = robot[R_QEX]
    c[5] = robot[R_B]
    c[6] = 1.0 / (1.0 - robot[R_B])
    c[7] = dt * robot[R_N]
    c[8] = robot[R_PATM]
    c[9] = robot[R_RT]
    c[10] = robot[R_PSUP] + robot[R_RIPPLE]
    c[11] = robot[R_AREA]
    c[12] = robot[R_A]
    c[13] = robot[R_K]
    c[14] = robot[R_BT]
    c[15] = robot[R_ARM]
    c[16] = 1.0 / robot[R_L0]
    c[17] = robot[R_EMIN]
    c[18] = robot[R_THMIN]
    c[19] = robot[R_THMAX]
    c[20] = robot[R_C]
    c[21] = robot[R_FRIC]
    c[22] = robot[R_FSMOOTH]
    c[23] = dt / robot[R_I]
    return c


@numba.njit(cache=True, error_model="numpy", inline="always")
def _substep(S, W, c, lanes, j, dt):
    """Physics step j of the tick, of ``dt`` [s], for the first ``lanes`` lanes: the valves'
    open fractions from their plans (:mod:`myodrive.insect.valves`), both BPAs, joint
    mechanics. Rows are LANES apart, so the lanes' loop vectorises (SIMD)."""
    local = (
        c[0],
        c[1],
        c[2],
        c[3],
        c[4],
        c[5],
        c[6],
        c[7],
        c[8],
        c[9],
        c[10],
        c[11],
        c[12],
        c[13],
        c[14],
    )
    arm, inv_length, emin, thmin, thmax = c[15], c[16], c[17], c[18], c[19]
    damping, friction, smoothing, impulse = c[20], c[21], c[22], c[23]
    L = LANES
    for lane in range(lanes):
        theta = S[X_TH * L + lane]
        omega = S[X_OM * L + lane]
        rate = arm * omega * inv_length
        vin_lev = _fraction(W, lane, 0, j)
        vin_dep = _fraction(W, lane, 1, j)
        vex_lev = _fraction(W, lane, 2, j)
        vex_dep = _fraction(W, lane, 3, j)
        # BPAs: the levator is longest at the upper stop, the depressor at the lower
        supply = W[W_SUPPLY * L + lane]
        eps_lev = emin + arm * (thmax - theta) * inv_length
        eps_dep = emin + arm * (theta - thmin) * inv_length
        p_lev = _pressure(S[X_P * L + lane], vin_lev, vex_lev, eps_lev, -rate, supply, local)
        p_dep = _pressure(S[(X_P + 1) * L + lane], vin_dep, vex_dep, eps_dep, rate, supply, local)
        S[X_P * L + lane] = p_lev
        S[(X_P + 1) * L + lane] = p_dep
        # joint: I dw/dt = r (F_dep - F_lev) - c w - smoothed Coulomb friction; rigid stops
        torque = arm * (_bpa_force(p_dep, eps_dep, local) - _bpa_force(p_lev, eps_lev, local))
        torque -= damping * omega + friction * omega / (abs(omega) + smoothing)
        omega += impulse * torque
        theta += dt * omega
        omega += (theta <= thmin) * (max(omega, 0.0) - omega)
        omega += (theta >= thmax) * (min(omega, 0.0) - omega)
        S[X_TH * L + lane] = min(max(theta, thmin), thmax)
        S[X_OM * L + lane] = omega
