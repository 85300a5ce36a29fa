"""Propellant draining: feeds (series, parallel, mixture ratio), flame-out, eqs. (1) and (2)
at every step, consumed propellant, and slosh frequency tracking sqrt(a/l(fill))."""

from __future__ import annotations

import numpy as np
import pytest

from generator import propellant as gp
from runtime.propulsion import G0
from runtime.scenario import constant


def cyl(name, pos, n_modes, load, radius=0.4, length=1.2, fluid="MON-3"):
    return {"name": name, "position": pos, "fluid": fluid, "slosh_modes": n_modes,
            "geometry": {"shape": "cylinder", "radius": radius, "length": length},
            "liquid_mass": load}


def fed_vehicle() -> dict:
    """Oxidizer: upper U in series before bottom B; fuel: two tanks in parallel."""
    return {
        "name": "fed",
        "dry": {"mass": 900.0, "com": [0.5, 0.0, 0.0], "inertia": [500.0, 600.0, 600.0]},
        "tanks": [
            cyl("U", [1.5, 0.0, 0.0], 1, 120.0),
            cyl("B", [0.0, 0.0, 0.0], 2, 200.0),
            cyl("F1", [0.2, 0.7, 0.0], 3, 90.0, fluid="MMH"),
            cyl("F2", [0.2, -0.7, 0.0], 1, 90.0, fluid="MMH"),
        ],
        "engines": [{
            "name": "main", "thrust": 20000.0, "isp": 300.0, "position": [-0.3, 0.0, 0.0],
            "direction": [1.0, 0.0, 0.0], "mixture_ratio": 2.0,
            "feed": {"oxidizer": [["U", "B"]], "fuel": [["F1"], ["F2"]]},
        }],
    }


@pytest.fixture(scope="module")
def fed_run(make_sim):
    sim = make_sim(fed_vehicle(), duration=80.0, step=0.04, throttle={"main": 1.0},
                   ratio_default=0.01, sample_every=1)
    return sim, sim.run()


def test_series_then_flameout_and_conservation(fed_run):
    sim, res = fed_run
    t = res.time
    U, B = res.channel("m_liq_U"), res.channel("m_liq_B")
    F1, F2 = res.channel("m_liq_F1"), res.channel("m_liq_F2")
    mdot = 20000.0 / (300.0 * G0)
    ox_rate, fu_rate = mdot * 2 / 3, mdot / 3
    # the bottom tank holds its load until the upper one is dry
    t_upper_dry = 120.0 / ox_rate
    before = t < t_upper_dry - 1e-9
    assert np.all(B[before] == 200.0)
    assert np.all(np.diff(U) <= 0) and np.all(U >= 0) and np.all(B >= 0)
    # oxidizer runs out first: flame-out exactly then
    t_out = 320.0 / ox_rate
    assert sim.prop.flameout["main"] == pytest.approx(t_out, rel=1e-12)
    assert ("main" in [e[1] for e in res.events if e[2] == "flame-out"])
    # consumed propellant equals the integral of the mass flow (exact for constant flow)
    for k in np.nonzero(t > 0)[0][::100]:
        tk = min(t[k], t_out)
        assert U[0] + B[0] - U[k] - B[k] == pytest.approx(ox_rate * tk, rel=1e-12)
        assert F1[0] - F1[k] == pytest.approx(fu_rate * tk / 2, rel=1e-12)
        assert F2[0] - F2[k] == pytest.approx(fu_rate * tk / 2, rel=1e-12)
    # after flame-out: no thrust, masses frozen, nothing negative or NaN
    after = t > t_out + 1e-9
    assert np.all(res.channel("thrust_total")[after] == 0.0)
    assert np.all(np.isfinite(res.X))
    assert U[-1] == 0.0 and B[-1] == 0.0 and F1[-1] > 0


def test_eqs_1_and_2_hold_at_every_step(fed_run):
    sim, res = fed_run
    spec = sim.spec
    worst = 0.0
    for k in range(0, len(res.t), 7):
        masses = np.array([res.channel(f"m_liq_{t.name}")[k] for t in spec.tanks])
        p = sim.mci.params(masses, np.zeros_like(masses))
        for j, tank in enumerate(spec.tanks):
            m_liq = masses[j]
            if m_liq <= 0:
                continue
            m0, h0 = p[sim.model.index("p", f"m0_{tank.name}")], p[
                sim.model.index("p", f"h0_{tank.name}")]
            ms, bs = [], []
            for i in range(1, tank.n_modes + 1):
                tag = f"{tank.name}_{i}"
                mi = p[sim.model.index("p", f"m_{tag}")]
                ms.append(mi)
                bs.append(p[sim.model.index("p", f"h_{tag}")] - p[sim.model.index("p", f"l_{tag}")])
            h_liq = gp.depth(tank, m_liq) / 2  # flat-bottom cylinder
            if m_liq < 1e-6 * gp.capacity(tank):
                continue  # empty: vanishing pendula keep the equations regular
            worst = max(worst, abs(m0 + sum(ms) - m_liq) / m_liq)
            moment = m0 * h0 + sum(a * b for a, b in zip(ms, bs, strict=True))
            worst = max(worst, abs(moment - m_liq * h_liq) / (m_liq * h_liq))
    assert worst <= 1e-12, worst


def test_parameter_rates_are_the_chain_rule(fed_run):
    """The rates fed to the plant equal d/dt of the fed parameters (finite differences)."""
    sim, res = fed_run
    k = 100
    masses = np.array([res.channel(f"m_liq_{t.name}")[k] for t in sim.spec.tanks])
    mdot = sim.prop.mass_flow(sim.commands, masses)
    dt = 1e-3
    p0 = sim.mci.params(masses, mdot)
    pp = sim.mci.params(masses + mdot * dt, mdot)
    pm = sim.mci.params(masses - mdot * dt, mdot)
    for tag in ("B_1", "B_2", "F1_3", "U_1"):
        for q, dq, ddq in (("l", "dl", "ddl"), ("h", "dh", "ddh")):
            i, di, ddi = (sim.model.index("p", f"{n}_{tag}") for n in (q, dq, ddq))
            assert p0[di] == pytest.approx((pp[i] - pm[i]) / (2 * dt), rel=1e-5, abs=1e-12)
            assert p0[ddi] == pytest.approx((pp[i] - 2 * p0[i] + pm[i]) / dt**2, rel=1e-3,
                                            abs=1e-9)


def test_slosh_frequency_tracks_sqrt_a_over_l(make_sim):
    """Heavy hub, hinge on the thrust line: the measured frequency of the free oscillation
    follows sqrt(a(t)/l(fill(t))) while the tank drains from 90 % to 25 %."""
    R, L = 0.5, 0.8
    doc = {
        "name": "drainfreq",
        "dry": {"mass": 2.0e5, "com": [0.0, 0.0, 0.0], "inertia": [1e5, 1e5, 1e5]},
        "tanks": [cyl("T", [0.0, 0.0, 0.0], 1, 0.9 * 1434.6 * np.pi * R**2 * L, R, L)],
        "engines": [{"name": "e", "thrust": 1.4e6, "isp": 1.4e6 / (12.0 * G0),
                     "position": [0.0, 0.0, 0.0], "direction": [1.0, 0.0, 0.0],
                     "feed": {"propellant": [["T"]]}}],
    }
    sim = make_sim(doc, duration=60.0, step=0.005, throttle={"e": 1.0},
                   initial={"theta_y_T_1": np.radians(1.0)})
    res = sim.run()
    t, th = res.time, res.channel("theta_y_T_1")
    omega_model = res.channel("omega_slosh_T_1")
    up = np.nonzero((th[:-1] < 0) & (th[1:] >= 0))[0]
    # linear interpolation of the upward zero crossings, then frequency per period
    tc = t[up] - th[up] * (t[up + 1] - t[up]) / (th[up + 1] - th[up])
    w_meas = 2 * np.pi / np.diff(tc)
    t_mid = 0.5 * (tc[1:] + tc[:-1])
    w_ref = np.interp(t_mid, t, omega_model)
    assert len(w_meas) > 20
    assert np.max(np.abs(w_meas / w_ref - 1)) < 2e-3
    assert w_ref[-1] / w_ref[0] > 1.01 or w_ref[-1] / w_ref[0] < 0.99  # it does change


def test_gravity_does_not_drain(make_sim):
    sim = make_sim(fed_vehicle(), duration=1.0, step=0.02, throttle={"main": 0.0},
                   gravity_N=constant([-1.62, 0.0, 0.0]))
    res = sim.run()
    assert np.all(res.channel("m_liq_U") == 120.0)
