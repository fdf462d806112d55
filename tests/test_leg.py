import numpy as np
import pytest
from scipy.integrate import solve_ivp

from myodrive.errors import LengthMismatchError, ParameterError
from myodrive.leg.anthropometry import leg, segment
from myodrive.leg.dynamics import energy, forward_dynamics, inverse_dynamics, terms


def test_winter_table():
    thigh, shank, foot = leg(75.0, 1.75)
    assert thigh.mass_kg == pytest.approx(7.5) and shank.mass_kg == pytest.approx(3.4875)
    assert thigh.length_m == pytest.approx(0.42875) and shank.com_m == pytest.approx(
        0.433 * shank.length_m
    )
    assert foot.inertia_kgm2 == pytest.approx(foot.mass_kg * (0.475 * foot.length_m) ** 2)
    with pytest.raises(ParameterError):
        segment("arm", 75, 1.75)
    with pytest.raises(ParameterError):
        segment("thigh", 5, 1.75)


def test_energy_is_conserved_without_input():
    chain = leg()

    def rhs(_, y):
        q, qd = y[:3], y[3:]
        return np.concatenate([qd, forward_dynamics(chain, q, qd, np.zeros(3))])

    y0 = np.array([-np.pi / 2 + 0.3, -0.4, 1.2, 0.5, -1.0, 0.2])
    solution = solve_ivp(rhs, (0, 2.0), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    e0 = energy(chain, y0[:3], y0[3:])
    e1 = energy(chain, solution.y[:3, -1], solution.y[3:, -1])
    assert abs(e1 - e0) < 1e-7 * abs(e0) + 1e-9
    assert np.ptp(solution.y[0]) > 0.5  # it really swung


def test_inverse_and_forward_dynamics_agree_and_mass_matrix_is_spd():
    chain = leg(60.0, 1.62)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, qd, qdd = rng.normal(0, 1, (3, 3))
        tau = inverse_dynamics(chain, q, qd, qdd)
        np.testing.assert_allclose(forward_dynamics(chain, q, qd, tau), qdd, atol=1e-9)
        mass, _, _ = terms(chain, q, qd)
        np.testing.assert_allclose(mass, mass.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(mass) > 0)
    with pytest.raises(LengthMismatchError):
        terms(chain, np.zeros(2), np.zeros(3))


def test_hanging_shank_is_a_physical_pendulum():
    shank = leg()[1:2]
    mass, _, gravity = terms(shank, np.array([-np.pi / 2 + 0.01]), np.zeros(1))
    seg = shank[0]
    assert mass[0, 0] == pytest.approx(seg.inertia_kgm2 + seg.mass_kg * seg.com_m**2)
    # small-angle restoring torque m g c sin(0.01)
    assert gravity[0] == pytest.approx(seg.mass_kg * 9.80665 * seg.com_m * np.sin(0.01), rel=1e-9)
