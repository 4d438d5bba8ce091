"""Two-disk collisions against the exact solution of a linear spring-dashpot.

Reference: for a linear contact of stiffness kn between masses m1, m2
(m_eff = m1 m2/(m1+m2)), omega = sqrt(kn/m_eff); contact lasts
pi/(omega sqrt(1-zeta^2)) and the restitution is e = exp(-zeta pi/sqrt(1-zeta^2)).
"""
import math

import numpy as np
import pytest

import dem

R = 1e-3
V = 0.5           # each disk approaches at V: relative normal speed 2V


def _pair(zeta=0.0, vt=0.0, mu=0.5, safety=0.02, gap=2e-6):
    st = dem.State.from_arrays([0.0, 2 * R + gap], [0.0, 0.0], [R, R],
                               vx_m_s=[V, -V], vy_m_s=[-vt / 2, vt / 2])
    cp = dem.ContactParams(normal_damping_ratio=zeta, friction=mu)
    sim = dem.Simulation(st, contact=cp, safety=safety)
    steps_in_contact = []

    def watch(s):
        d = math.hypot(st.x_m[1] - st.x_m[0], st.y_m[1] - st.y_m[0])
        steps_in_contact.append(d < 2 * R)

    sim.run(int(6e-6 / sim.dt_s), callback=watch, every=1)
    return st, cp, sim, np.array(steps_in_contact)


def _omega(st, cp):
    meff = st.mass_kg[0] * st.mass_kg[1] / (st.mass_kg[0] + st.mass_kg[1])
    return math.sqrt(cp.kn_N_m(st.thickness_m) / meff)


def test_normal_elastic_collision_energy_momentum_duration():
    st, cp, sim, on = _pair()
    w = _omega(st, cp)
    duration = on.sum() * sim.dt_s
    assert not on[-1], "the disks must have separated"
    assert abs(duration - math.pi / w) <= 2 * sim.dt_s
    # elastic: relative velocity reversed, kinetic energy back, momentum zero
    vrel = st.vx_m_s[1] - st.vx_m_s[0]
    assert vrel == pytest.approx(2 * V, rel=1e-3)
    e = sim.energy()
    ke0 = 2 * 0.5 * st.mass_kg[0] * V ** 2
    assert e.kinetic_J == pytest.approx(ke0, rel=1e-3)
    assert abs(np.dot(st.mass_kg, st.vx_m_s)) < 1e-12 * st.mass_kg[0] * V
    assert np.all(st.vy_m_s == 0.0) and np.all(st.omega_rad_s == 0.0)


@pytest.mark.parametrize("zeta", [0.1, 0.3])
def test_viscous_restitution_and_duration(zeta):
    st, cp, sim, on = _pair(zeta=zeta)
    w = _omega(st, cp)
    e_exact = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert dem.damping_ratio_to_restitution(zeta) == pytest.approx(e_exact, rel=1e-14)
    e_sim = (st.vx_m_s[1] - st.vx_m_s[0]) / (2 * V)
    assert e_sim == pytest.approx(e_exact, rel=1e-2)
    duration = on.sum() * sim.dt_s
    assert abs(duration - math.pi / (w * math.sqrt(1 - zeta ** 2))) <= 2 * sim.dt_s
    bal = sim.energy()
    ke0 = 2 * 0.5 * st.mass_kg[0] * V ** 2
    # the dashpot took what the rebound lacks
    assert bal.viscous_J == pytest.approx(ke0 * (1 - e_sim ** 2), rel=1e-2)
    assert abs(bal.residual_J) < 1e-3 * ke0
    assert abs(np.dot(st.mass_kg, st.vx_m_s)) < 1e-12 * st.mass_kg[0] * V


def test_restitution_round_trip():
    for e in (0.1, 0.5, 0.9, 1.0):
        z = dem.restitution_to_damping_ratio(e)
        assert dem.damping_ratio_to_restitution(z) == pytest.approx(e, rel=1e-12)
    with pytest.raises(dem.DemError, match="restitution e=0.0"):
        dem.restitution_to_damping_ratio(0.0)


def test_oblique_sliding_collision():
    """Gross sliding throughout: tangential impulse = mu * normal impulse, the
    spins follow I dw = -r J_t, and angular momentum is conserved."""
    mu = 0.3
    # start touching so the normal is x at first contact (it turns by ~vt*T/d = 2.5e-3)
    st, cp, sim, on = _pair(vt=5.0, mu=mu, gap=1e-9)
    m, r, inertia = st.mass_kg[1], R, st.inertia_kg_m2[1]
    jn = m * (st.vx_m_s[1] - (-V))          # normal impulse on disk 2 (normal ~ x)
    jt = m * (st.vy_m_s[1] - 2.5)           # tangential impulse on disk 2
    assert jn > 0
    assert abs(jt) / jn == pytest.approx(mu, rel=1e-2)
    # tangential force on j along t=(-ny, nx)=(0,1) is jt; moment on both -r*jt
    assert st.omega_rad_s[1] == pytest.approx(-r * jt / inertia, rel=1e-2)
    assert st.omega_rad_s[0] == pytest.approx(st.omega_rad_s[1], rel=1e-9)
    L = (st.mass_kg * (st.x_m * st.vy_m_s - st.y_m * st.vx_m_s)).sum() \
        + (st.inertia_kg_m2 * st.omega_rad_s).sum()
    L0 = m * (2 * R + 1e-9) * 2.5   # disk 2 at (d, 0) with vy = +2.5, disk 1 at the origin
    assert L == pytest.approx(L0, rel=1e-9)
    bal = sim.energy()
    assert bal.friction_contacts_J > 0
    assert abs(bal.residual_J) < 1e-3 * bal.initial_J
