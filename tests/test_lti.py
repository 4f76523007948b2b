"""The rational LTI models against the exact impedance model."""
import dataclasses
import json

import control
import numpy as np
import pytest

import hisride
from hisride.accuracy import accuracy, entry_errors
from hisride.hydraulics.network import port_areas, volume_stiffness
from hisride.hydraulics.rational import his_block, pipe_branches
from hisride.mechanics import MECH_OUTPUTS, mechanical_block
from hisride.modes import lti_modes
from hisride.statespace import ROAD_INPUTS, assemble, freqresp, lti_frf
from variants import asymmetric, long_thin


@pytest.fixture(scope="module")
def variants(car):
    return {"canonical": car, "long_thin": long_thin(car), "asymmetric": asymmetric(car)}


@pytest.mark.parametrize("name", ["canonical", "long_thin", "asymmetric"])
def test_default_order_meets_1_percent_and_1_degree(variants, name):
    acc = accuracy(variants[name], (0.0, 20.0))
    assert acc.max_mag <= 0.01, acc.max_mag
    assert acc.max_phase_deg <= 1.0, acc.max_phase_deg


@pytest.mark.parametrize("name,at_least", [("canonical", 0.08), ("long_thin", 0.5)])
def test_naive_lumped_poiseuille_model_misses(variants, name, at_least):
    """One lumped segment per pipe with the steady Poiseuille resistance: the
    bound is not trivially met, the frequency-dependent friction matters."""
    v = variants[name]
    h = v.hydraulics
    circuits = tuple(dataclasses.replace(c, elements=tuple(
        dataclasses.replace(e, friction="linear") if isinstance(e, hisride.Pipe) else e
        for e in c.elements)) for c in h.circuits)
    naive = assemble(dataclasses.replace(v, hydraulics=dataclasses.replace(h, circuits=circuits)),
                     3, 1)
    acc = accuracy(v, (0.0, 20.0), sys=naive)
    assert acc.max_mag >= at_least


def test_error_decreases_with_order(car):
    errs = [accuracy(car, (0, 20), n_freq=801, branches=k).max_mag for k in (0, 1, 2, 3, 4)]
    assert all(b < a for a, b in zip(errs, errs[1:])), errs


def test_pipe_branches_keep_dc_resistance_and_inertance(car):
    fluid = car.hydraulics.fluid
    pipe = car.hydraulics.circuits[0].elements[1]
    for k in (0, 1, 3, 8):
        ind, res = pipe_branches(pipe, fluid, k)
        g = 1 / ind
        a = res / ind
        assert np.all(ind > 0) and np.all(res > 0)
        r_dc = 128 * fluid.dynamic_viscosity / (np.pi * pipe.diameter ** 4)
        assert 1 / np.sum(g / a) == pytest.approx(r_dc, rel=1e-12)
        assert np.sum(g / a ** 2) * r_dc ** 2 == pytest.approx(4 / 3 * fluid.density / pipe.area,
                                                               rel=1e-10)


def test_all_branches_reproduce_the_exact_friction_factor(car):
    """The modal expansion converges to -J0/J2 as branches grow."""
    from hisride.hydraulics.elements import pipe_friction_factor
    fluid = car.hydraulics.fluid
    pipe = car.hydraulics.circuits[0].elements[1]
    s = 2j * np.pi * np.linspace(0.1, 20, 50)
    ind, res = pipe_branches(pipe, fluid, 60)
    zs = 1 / np.sum(1 / (s[:, None] * ind + res), axis=1)
    exact = s * fluid.density / pipe.area * pipe_friction_factor(pipe, fluid, s)
    np.testing.assert_allclose(zs, exact, rtol=2e-4)


@pytest.mark.parametrize("name", ["canonical", "asymmetric"])
def test_lti_poles_match_exact_roots(variants, name):
    v = variants[name]
    exact = hisride.exact_modes(v)
    ss = lti_modes(v)
    for a, e in zip(ss, exact):
        assert a.label == e.label
        assert abs(a.f_hz - e.f_hz) <= 0.005 * e.f_hz
        assert abs(a.zeta - e.zeta) <= 0.02 * e.zeta
    assert all(m.label == "hydraulic" for m in ss.extra)
    assert len(ss.extra) > 0


def test_long_thin_modes_match(variants, fleet):
    """On 2.5 m x 10 mm lines the fluid columns ride on the wheels as added
    mass: both hop modes drop to about 5 Hz (canonical: 8.6 Hz); the LTI
    model follows all four modes."""
    v = variants["long_thin"]
    exact, ss = hisride.exact_modes(v), lti_modes(v)
    assert exact.hop_bounce.f_hz < 0.6 * fleet.modes.hop_bounce.f_hz
    for label in ("bounce", "roll", "hop_bounce", "hop_roll"):
        assert abs(ss[label].f_hz - exact[label].f_hz) <= 0.005 * exact[label].f_hz
        assert abs(ss[label].zeta - exact[label].zeta) <= 0.02 * exact[label].zeta


def test_exact_search_started_from_lti_poles(car, fleet):
    starts = {m.label: m.pole for m in lti_modes(car)}
    again = hisride.exact_modes(car, starts=starts)
    for a, e in zip(again, fleet.modes):
        assert abs(a.pole - e.pole) < 1e-9 * abs(e.pole)


def test_no_algebraic_loop(car):
    mech = mechanical_block(car)
    his = his_block(car.hydraulics)
    fed = [mech.output_labels.index(s) for s in ("e_l", "e_r", "edot_l", "edot_r")]
    forces = [mech.input_labels.index(s) for s in ("F_l", "F_r")]
    assert np.all(np.asarray(mech.D)[np.ix_(fed, forces)] == 0)
    rates = [his.input_labels.index(s) for s in ("edot_l", "edot_r")]
    assert np.all(np.asarray(his.D)[:, rates] == 0)


def test_static_gain_equals_exact_quasi_static_limit(car):
    sys = hisride.lti(car)
    g0 = control.dcgain(sys)
    out = sys.output_labels
    t0 = hisride.frf(car, [0.0])[0]
    for i, dof in enumerate(("y_wl", "y_wr", "y", "theta")):
        np.testing.assert_allclose(g0[out.index(dof), :2], t0[i], atol=1e-9)
    # common input lifts everything by the input, opposite input rolls by 1/b
    b = car.body.half_spacing
    np.testing.assert_allclose(g0[[out.index(d) for d in ("y", "theta")], :2] @ [1, -1],
                               [0, 1 / b], atol=1e-9)


def test_hydraulic_block_is_stable_and_passive(car):
    his = his_block(car.hydraulics)
    assert np.all(control.poles(his).real < 0)
    w = 2 * np.pi * np.logspace(-2, 3, 300)
    g = freqresp(his, w)
    f_rows = [his.output_labels.index(s) for s in ("F_l", "F_r")]
    g_e = g[:, f_rows][:, :, :2]
    g_edot = g[:, f_rows][:, :, 2:]
    # F = -Z(jw) edot with e = edot / (jw): Z must be positive real
    z = -(g_edot + g_e / (1j * w[:, None, None]))
    herm = 0.5 * (z + np.conj(np.swapaxes(z, 1, 2)))
    eig = np.linalg.eigvalsh(herm)
    assert np.all(eig >= -1e-9 * np.abs(eig).max(axis=1, keepdims=True))


@pytest.mark.parametrize("branches,bound", [(3, 0.015), (6, 0.002)])
def test_hydraulic_block_matches_exact_strut_stiffness(car, branches, bound):
    """F = -K_strut(s) e from the block alone vs the exact circuits.  The block
    alone is 1.3 % off at the default order (the car's FRFs, 0.7 %: the tyres and
    springs share the load) and converges to 0.1 % by 6 branches, where the
    single Pi-section per pipe starts to dominate."""
    h = car.hydraulics
    his = his_block(h, branches)
    f = np.linspace(0.05, 20, 400)
    s = 2j * np.pi * f
    g = freqresp(his, 2 * np.pi * f)[:, :2]
    k_lti = -(g[:, :, :2] + s[:, None, None] * g[:, :, 2:])
    k_exact = np.zeros((f.size, 2, 2), complex)
    for c in h.circuits:
        a = port_areas(c, h)
        sides = [("left", "right").index(p.side) for p in c.ports]
        kv = volume_stiffness(c, h, s)
        for i in range(2):
            for j in range(2):
                k_exact[:, sides[i], sides[j]] += a[i] * kv[:, i, j] * a[j]
    mag, phase = entry_errors(k_lti, k_exact)
    assert mag.max() < bound and phase.max() < 100 * bound


def test_named_signals_survive_the_assembly(car):
    sys = hisride.lti(car)
    assert sys.input_labels == list(ROAD_INPUTS)
    assert sys.output_labels[:len(MECH_OUTPUTS)] == list(MECH_OUTPUTS)
    assert {"p_left_lower", "p_left_upper", "p_right_lower", "p_right_upper"} <= set(sys.output_labels)
    assert any(lbl.startswith("his_") for lbl in sys.state_labels)
    conv = hisride.lti(car.conventional(20e3, 1500.0))
    assert conv.nstates == 8 and conv.input_labels == list(ROAD_INPUTS)


def test_connection_table_names_both_blocks(car, capsys):
    hisride.lti(car).connection_table(show_names=True)
    rows = {line.split("|")[0].strip(): [c.strip() for c in line.split("|")[1:]]
            for line in capsys.readouterr().out.splitlines() if "|" in line}
    assert rows["F_l"] == ["his", "mech"]
    assert rows["edot_l"][0] == "mech" and "his" in rows["edot_l"][1]
    assert rows["xi_l"] == ["input", "mech"]


def test_freqresp_equals_python_control(car):
    sys = hisride.lti(car)
    w = 2 * np.pi * np.array([0.3, 1.1, 7.0, 19.0])
    ours = freqresp(sys, w)
    ref = np.moveaxis(control.frequency_response(sys, w, squeeze=False).complex, -1, 0)
    np.testing.assert_allclose(ours, ref, rtol=1e-8, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("variant", ["canonical", "asymmetric"])
def test_frf_method_ss_has_the_exact_layout(variants, variant):
    """Entry by entry (DOF or output x road input) the ss FRFs are the exact ones
    within the model's 1 % bound: a swapped input, DOF or output would be off by
    far more (theta and the cross terms change sign between the inputs)."""
    car = variants[variant]
    f = np.linspace(0, 20, 101)
    t_ss, t_ex = hisride.frf(car, f, method="ss"), hisride.frf(car, f)
    assert t_ss.shape == t_ex.shape == (101, 4, 2)
    h_ss, h_ex = hisride.output_frf(car, f, method="ss"), hisride.output_frf(car, f)
    assert h_ss.shape == h_ex.shape == (101, 6, 2)
    for ss, ex in ((t_ss, t_ex), (h_ss, h_ex)):
        mag, phase = entry_errors(ss, ex)
        assert mag.max() < 0.01 and phase.max() < 1.0
        swapped, _ = entry_errors(ss[:, :, ::-1], ex)
        assert swapped.max() > 0.5


def test_tyre_force_needs_the_road_velocity_input(car):
    """lti_frf adds j omega times the xidot inputs: the tyre force's c_t xidot
    term.  Without it the tyre forces miss by c_t omega / |k_t + j c_t omega|
    (4 % at 20 Hz: c_t = 100 N s/m, k_t = 150 kN/m), far outside the 1 % bound,
    while the other outputs, which xidot does not reach, are unchanged."""
    from hisride.vehicle import DOFS, OUTPUTS
    sys = hisride.lti(car)
    f = np.linspace(0, 20, 101)
    t, h = lti_frf(car, f, sys)
    rows = [sys.output_labels.index(n) for n in list(DOFS) + list(OUTPUTS)]
    heights_only = freqresp(sys, 2 * np.pi * f)[:, rows][:, :, :2]
    h_ex = hisride.output_frf(car, f)
    tyre = [OUTPUTS.index("tyre_force_left"), OUTPUTS.index("tyre_force_right")]
    others = [i for i in range(len(OUTPUTS)) if i not in tyre]
    mag, _ = entry_errors(heights_only[:, 4:], h_ex)
    assert mag[tyre[0], 0] > 0.03 and mag[tyre[1], 1] > 0.03   # each tyre on its own track
    assert entry_errors(h, h_ex)[0][tyre].max() < 0.01
    np.testing.assert_allclose(heights_only[:, 4:][:, others], h[:, others], rtol=1e-12,
                               atol=1e-12 * np.abs(h[:, others]).max())
    np.testing.assert_allclose(heights_only[:, :4], t, rtol=1e-12, atol=1e-14)


def test_static_roll_moment_on_the_lti_body(car):
    """A static moment M on the body of the LTI model (an extra input on the
    theta-rate state, M / I): x = -A^-1 B M.  The rational circuits keep the
    exact static limit (every volume, the volume invariant), so the result is
    the exact model's D(0)^-1 [0, 0, 0, M] (tests/test_vehicle.py checks that
    against its closed form) to 1e-9, and the chamber pressures are
    p_A = -(A_p + A_a) e_l / C, p_B = -p_A: the volume a roll of the struts
    draws from each circuit over its capacitance."""
    from hisride.hydraulics.network import total_capacitance
    from hisride.vehicle import dynamic_stiffness
    sys = hisride.lti(car)
    a, c = np.asarray(sys.A), np.asarray(sys.C)
    load = np.zeros(a.shape[0])
    load[sys.state_labels.index("mech_theta_rate")] = 1 / car.body.roll_inertia
    moment = 800.0
    y = dict(zip(sys.output_labels, c @ np.linalg.solve(a, -load * moment)))
    exact = np.linalg.solve(dynamic_stiffness(car, [0.0])[0].real, [0, 0, 0, moment])
    got = [y[d] for d in ("y_wl", "y_wr", "y", "theta")]
    np.testing.assert_allclose(got, exact, rtol=1e-9, atol=1e-9 * exact[3])
    h = car.hydraulics
    cyl, b = h.cylinder_left, car.body.half_spacing
    e_l = y["y"] + b * y["theta"] - y["y_wl"]
    p_a = -(cyl.area_lower + cyl.area_upper) * e_l / total_capacitance(h.circuits[0], h)
    for name, p in (("p_left_lower", p_a), ("p_right_upper", p_a),
                    ("p_right_lower", -p_a), ("p_left_upper", -p_a)):
        assert y[name] == pytest.approx(p, rel=1e-9), name


def test_ports_joined_only_through_an_accumulator_branch(car):
    """Two chambers on one manifold with an accumulator behind a valve, no valve
    or pipe between them: the exact model has a finite volume stiffness
    s / (s (C_0 + C_1) + Y_branch) [[1, 1], [1, 1]], and the lumped network is
    one node with both ports on it.  Every element is lumped (no pipes), so the
    rational model should be the exact one: rtol 1e-9."""
    h = car.hydraulics
    branch = h.circuits[0].elements[2]
    circuits = tuple(dataclasses.replace(c, elements=(branch,)) for c in h.circuits)
    v = dataclasses.replace(car, name="manifold",
                            hydraulics=dataclasses.replace(h, circuits=circuits))
    f = np.linspace(0.0, 20.0, 41)
    exact = hisride.frf(v, f)
    np.testing.assert_allclose(lti_frf(v, f, assemble(v))[0], exact, rtol=1e-9,
                               atol=1e-12 * np.abs(exact).max())


def test_time_simulation_agrees_with_the_exact_frf(car):
    """forced_response of the LTI model, steady sine at 3 Hz under the left
    wheel, vs the exact FRF: amplitude and phase of the body roll."""
    sys = hisride.lti(car)
    f0 = 3.0
    t = np.arange(0, 8.0, 1e-3)
    u = np.zeros((4, t.size))
    u[0] = 0.01 * np.sin(2 * np.pi * f0 * t)
    u[2] = 0.01 * 2 * np.pi * f0 * np.cos(2 * np.pi * f0 * t)
    resp = control.forced_response(sys, t, u)
    late = t >= 5.0  # transients (slowest pole ~1.3 1/s) decayed by e^-6
    basis = np.exp(-2j * np.pi * f0 * t[late])
    expected = -1j * hisride.frf(car, [f0])[0, 3, 0] * 0.01  # sin = cos delayed by 90 deg
    got = 2 * np.mean(resp.outputs[sys.output_labels.index("theta")][late] * basis)
    assert abs(got - expected) <= 0.01 * abs(expected)


def test_cli_check_and_ss_modes(capsys):
    from hisride.cli import main
    assert main(["check", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["band_hz"] == [0.0, 20.0]
    assert data["max_rel_err_mag"] <= 0.01 and data["max_err_phase_deg"] <= 1.0
    assert set(data["n_states"]) == {"his", "equivalent_bounce", "equivalent_roll"}
    assert set(data["modes_ss_vs_exact"]) == {"bounce", "roll", "hop_bounce", "hop_roll"}
    assert set(data["modes_ss_vs_exact"]["roll"]) == {"f_rel_err", "zeta_rel_err"}
    assert main(["check", "--branches", "0"]) == 1
    capsys.readouterr()
    assert main(["modes", "--method", "ss", "--json"]) == 0
    ss = json.loads(capsys.readouterr().out)
    assert main(["modes", "--json"]) == 0
    ex = json.loads(capsys.readouterr().out)
    assert ss.keys() == ex.keys()
    for k in ss:
        assert ss[k].keys() == ex[k].keys()


def test_bode_overlay_and_pole_map(fleet, tmp_path):
    from hisride.plots import plot_bode_overlay, plot_pole_map, save
    from hisride.vehicle import named_frf
    f = np.logspace(-1, 1.5, 60)
    systems = {n: hisride.lti(v) for n, v in fleet.vehicles.items()}
    exact = {n: named_frf(v, f) for n, v in fleet.vehicles.items()}
    fig, axes = plot_bode_overlay(f, systems, exact)
    assert axes.shape == (2, 4)
    assert len(axes[0, 0].get_lines()) >= 6
    assert save(fig, tmp_path / "bode.png").stat().st_size > 10_000
    fig, ax = plot_pole_map(systems, {"his": fleet.modes})
    assert save(fig, tmp_path / "poles.png").stat().st_size > 5_000
    with pytest.raises(hisride.ParameterError):
        plot_bode_overlay(f, systems, exact, pairs=[("xi_l", "nonexistent")])


def test_his_block_is_the_interconnection_of_its_circuits(car):
    """Per-circuit blocks joined by control.interconnect with summing junctions
    give the same system as the stacked HIS block."""
    from hisride.hydraulics.rational import circuit_block
    h = car.hydraulics
    blocks = [circuit_block(c, h) for c in h.circuits]
    sums = [control.summing_junction([f"{c.name}_F_{side}" for c in h.circuits], f"F_{side}")
            for side in ("l", "r")]
    joined = control.interconnect(blocks + sums, inplist=["e_l", "e_r", "edot_l", "edot_r"],
                                  outlist=["F_l", "F_r"], check_unused=False)
    his = his_block(h)
    w = 2 * np.pi * np.array([0.2, 1.0, 5.0, 20.0])
    np.testing.assert_allclose(freqresp(joined, w), freqresp(his, w)[:, :2], rtol=1e-10)


def test_freqresp_falls_back_for_a_defective_matrix():
    jordan = control.ss([[-1.0, 1.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    w = np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(freqresp(jordan, w)[:, 0, 0], 1 / (1j * w + 1) ** 2, rtol=1e-10)


def test_other_arrangement_is_configuration_not_code(car):
    """Accumulators at both ends, one behind a pipe: the exact static limit,
    passivity, and the LTI model's accuracy hold for this circuit too."""
    from variants import two_accumulators
    from hisride.hydraulics.network import his_stiffness, total_capacitance
    v = two_accumulators(car)
    h = v.hydraulics
    cap = total_capacitance(h.circuits[0], h)
    acc = 0.4e-3 / (1.4 * 1.5e6)
    pipes = (np.pi * 0.012 ** 2 / 4 * 0.3 + np.pi * 0.02 ** 2 / 4 * 2.0) / 1.5e9
    assert cap == pytest.approx(2 * acc + pipes + (2.0e-4 + 1.5e-4) / 1.5e9, rel=1e-12)
    cyl, b = h.cylinder_left, v.body.half_spacing
    k0 = his_stiffness(h, b, [0.0])[0].real
    assert k0[3, 3] == pytest.approx(2 * b ** 2 * (cyl.area_lower + cyl.area_upper) ** 2 / cap)
    acc_err = accuracy(v, (0.0, 20.0))
    assert acc_err.max_mag <= 0.01 and acc_err.max_phase_deg <= 1.0
    exact, ss = hisride.exact_modes(v), lti_modes(v)
    for label in ("bounce", "roll"):
        assert abs(ss[label].f_hz / exact[label].f_hz - 1) < 0.005


def test_lumped_network_converges_to_the_transfer_matrix_model(car):
    """Two independent formulations of the same physics: the rational RLC
    network (modal pipe branches, Pi-sections, state space) and the exact
    transfer-matrix model (Bessel functions, cosh/sinh) agree to 2e-5 over
    0-50 Hz once the network is refined (12 branches, 4 sections per pipe)."""
    acc = accuracy(car, (0.0, 50.0), n_freq=801, branches=12, segments=4)
    assert acc.max_mag < 1e-4 and acc.max_phase_deg < 0.01


def test_lti_modes_of_a_system_of_another_order(car):
    """lti_modes reads the modes from the system it is given, whatever its order."""
    exact = hisride.exact_modes(car)
    for sys in (hisride.lti(car, branches=4), assemble(car, 3, 2)):
        modes = lti_modes(car, sys)
        for label in ("bounce", "roll"):
            assert modes[label].f_hz == pytest.approx(exact[label].f_hz, rel=0.005)


def test_entry_errors_phase_is_the_largest_angle_of_the_ratio():
    """entry_errors finds the worst phase on tan(|angle| / 2) of approx conj(exact)
    and takes the angle there only; it must equal the plain definition,
    max |angle(approx / exact)| over points where |exact| > 10 % of the
    normaliser and approx != 0, to rounding, with zeros, sign flips (180 deg),
    NaNs, floors and a broadcast batch axis."""
    rng = np.random.default_rng(11)

    def plain(approx, exact, floor=None):
        peak = np.max(np.abs(exact), axis=0)
        scale = peak if floor is None else np.maximum(peak, floor)
        big = (np.abs(exact) > 0.1 * scale) & (approx != 0)
        ratio = np.where(big, approx / np.where(big, exact, 1.0), 1.0)
        return np.max(np.abs(np.degrees(np.angle(ratio))), axis=0)

    for trial in range(400):
        shape = (int(rng.integers(1, 40)), 3, 2)
        exact = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        approx = exact * (1 + 10.0 ** rng.uniform(-6, 0.5, shape)
                          * np.exp(1j * rng.uniform(-np.pi, np.pi, shape)))
        if trial % 5 == 0:
            approx[0] = 0
        if trial % 7 == 0:
            approx[-1] = -exact[-1]
        if trial % 11 == 0:
            approx[:] = 0
        if trial % 13 == 0:
            approx[min(1, shape[0] - 1)] = np.nan
        floor = None if trial % 2 else np.abs(exact).max(axis=0) * rng.uniform(0.5, 2.0)
        with np.errstate(invalid="ignore"):
            want = plain(approx, exact, floor)
        _, got = entry_errors(approx, exact, floor)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    exact = rng.standard_normal((30, 1, 3, 2)) + 1j * rng.standard_normal((30, 1, 3, 2))
    approx = exact * (1 + 0.1 * rng.standard_normal((30, 5, 3, 2)))
    scale = np.abs(exact).max(axis=0)
    mag, phase = entry_errors(approx, exact, scale)
    for i in range(5):
        m_i, p_i = entry_errors(approx[:, i], exact[:, 0], scale[0])
        np.testing.assert_array_equal(mag[i], m_i)
        np.testing.assert_allclose(phase[i], p_i, rtol=1e-13, atol=0)
