"""The self-sizing LTI model: the order it chooses, its checks and its limits (issue 8)."""
import dataclasses
import os
import re
import time
import warnings

import numpy as np
import pytest

import hisride
from hisride import order as order_mod
from hisride.accuracy import MAG_BOUND, PHASE_BOUND_DEG, accuracy, entry_errors, exact_reference
from hisride.mechanics import DOFS
from hisride.order import AccuracyWarning, LtiOrder, check_order, lti_order, rational_frf
from hisride.statespace import assemble, freqresp, lti_frf, vehicle_blocks
from hisride.vehicle import OUTPUTS
from plausible import plausible_cars
from variants import asymmetric, long_thin, two_accumulators

ENTRY = re.compile(r"\b(" + "|".join(DOFS + OUTPUTS) + r")/xi_[lr]\b")


def scaled_valves(car, k, name):
    """Every valve resistance (cylinder and accumulator valves) times ``k``."""
    def element(e):
        if isinstance(e, hisride.Valve):
            return hisride.Valve(e.resistance * k)
        if isinstance(e, hisride.Branch):
            return hisride.Branch(e.accumulator, tuple(
                hisride.Valve(x.resistance * k) if isinstance(x, hisride.Valve) else x
                for x in e.elements))
        return e
    return dataclasses.replace(car, name=name, hydraulics=car.hydraulics.map_elements(element))


def long_lines(car, length):
    """All pipes ``length`` long: the fluid columns resonate near c / 4L."""
    hyd = car.hydraulics.map_elements(
        lambda e: dataclasses.replace(e, length=length) if isinstance(e, hisride.Pipe) else e)
    return dataclasses.replace(car, name=f"lines-{length:g}m", hydraulics=hyd)


@pytest.fixture(scope="module")
def cars(car):
    return {"canonical": car, "long_thin": long_thin(car), "asymmetric": asymmetric(car),
            "two_accumulators": two_accumulators(car),
            "valves_x0.01": scaled_valves(car, 0.01, "valves-x0.01")}


def _quiet_lti(v, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return hisride.lti(v, **kw)


def test_canonical_car_keeps_the_first_wave_model(car):
    """3 branches, 1 section meet the bound on the canonical car: the auto
    order is that one, so its model (and every H2 number) is unchanged."""
    o = lti_order(car)
    assert (o.branches, o.segments, o.uniform, o.n_states) == (3, 1, True, 34)
    assert o.within() and o.evaluations == 1
    sys = _quiet_lti(car)
    w = 2 * np.pi * np.linspace(0, 20, 41)
    np.testing.assert_allclose(freqresp(sys, w), freqresp(assemble(car, 3, 1), w), rtol=1e-12,
                               atol=1e-15)


@pytest.mark.parametrize("name", ["canonical", "long_thin", "asymmetric", "two_accumulators",
                                  "valves_x0.01"])
def test_auto_order_meets_the_bound(cars, name):
    """The state-space cross-check of the built model, not the selector's own
    numbers, is within 1 % / 1 deg; and the selector's numbers are the
    cross-check's."""
    v = cars[name]
    sys = _quiet_lti(v)
    acc = accuracy(v, (0.0, 20.0), sys=sys)
    assert acc.max_mag <= MAG_BOUND and acc.max_phase_deg <= PHASE_BOUND_DEG
    o = lti_order(v)
    assert o.n_states == sys.nstates == acc.n_states
    assert o.max_mag == pytest.approx(acc.max_mag, rel=1e-6)
    assert o.max_phase_deg == pytest.approx(acc.max_phase_deg, rel=1e-6, abs=1e-9)


def test_small_valve_resistances_need_and_get_a_finer_model(cars):
    """Valves x0.01: the default order misses (3.5 %, 2.1 deg), the auto order meets."""
    v = cars["valves_x0.01"]
    assert not check_order(v, 3, 1).within()
    o = lti_order(v)
    assert o.within() and o.n_states > 34


SAMPLE = (0, 1, 2, 13, 16, 27)   # of plausible_cars(28, 2026); 13, 16, 27 miss the default


@pytest.fixture(scope="module")
def sample():
    population = plausible_cars(max(SAMPLE) + 1, 2026)
    return [population[i] for i in SAMPLE]


def test_plausible_sample_meets_the_bound(sample):
    missed = [v.name for v in sample if not check_order(v, 3, 1).within()]
    assert len(missed) >= 2, f"the sample must exercise the escalation; default misses {missed}"
    for v in sample:
        sys = _quiet_lti(v)
        acc = accuracy(v, (0.0, 20.0), sys=sys)
        assert acc.within(), (v.name, acc.max_mag, acc.max_phase_deg)
        assert lti_order(v).n_states == sys.nstates


def test_per_pipe_order_is_cheaper_than_its_uniform_cover(sample):
    """On a car the default misses, pipes get different orders, and the model
    has fewer states than the uniform order that covers every pipe."""
    per_pipe = [lti_order(v) for v in sample if not lti_order(v).uniform]
    assert per_pipe, "some car of the sample needs per-pipe orders"
    for o, v in ((o, v) for v in sample for o in [lti_order(v)] if not o.uniform):
        assert len({(p.branches, p.segments) for p in o.pipes}) > 1
        assert o.n_states < assemble(v, o.branches, o.segments).nstates


def test_escalated_orders_are_locally_minimal(sample):
    """Past the default, no pipe can lose a branch or a section and keep the
    bound (the pruning pass); one pipe may end below the default order."""
    below_default = False
    for v in sample:
        o = lti_order(v)
        if o.evaluations == 1:
            continue                                 # the default met the bound
        f, t_ex, h_ex, floor_t, floor_h = exact_reference(v, (0.0, 20.0), order_mod.N_FREQ)
        for path, (b, s) in o.orders.items():
            below_default |= b < 3
            for step in ((b - 1, s), (b, s - 1)):
                if step[0] < 0 or step[1] < 1:
                    continue
                t, h = rational_frf(v, f, 3, 1, {**o.orders, path: step})
                mag = max(entry_errors(t, t_ex, floor_t)[0].max(),
                          entry_errors(h, h_ex, floor_h)[0].max())
                phase = max(entry_errors(t, t_ex, floor_t)[1].max(),
                            entry_errors(h, h_ex, floor_h)[1].max())
                assert mag > MAG_BOUND or phase > PHASE_BOUND_DEG, (v.name, path, step)
    assert below_default


def test_modes_of_a_per_pipe_model_match_the_exact_roots(sample):
    v = next(v for v in sample if not lti_order(v).uniform)
    exact, ss = hisride.exact_modes(v), hisride.lti_modes(v, _quiet_lti(v))
    for label in ("bounce", "roll", "hop_bounce", "hop_roll"):
        assert abs(ss[label].f_hz / exact[label].f_hz - 1) < 0.005, label
        assert abs(ss[label].zeta / exact[label].zeta - 1) < 0.02, label


@pytest.mark.skipif(not os.environ.get("HISRIDE_SLOW"), reason="campaign: set HISRIDE_SLOW=1")
@pytest.mark.slow
def test_campaign_165_plausible_cars():
    """Issue 8's population: every car gets a model within the bound (by the
    state-space cross-check) or a ModelError that says to use the exact methods."""
    for v in plausible_cars(165, 2026):
        try:
            sys = _quiet_lti(v)
        except hisride.ModelError as err:
            assert "exact" in str(err) and ENTRY.search(str(err))
            continue
        assert accuracy(v, (0.0, 20.0), sys=sys).within(), v.name


def test_bound_is_pinned_by_models_either_side(car):
    """Accepted: the canonical default (0.72 %, 0.64 deg).  Rejected by one
    bound only: plausible car 16 (1.24 %, 0.69 deg) and car 49 (0.35 %,
    1.03 deg).  So the magnitude bound sits in 0.72-1.24 % and the phase bound
    in 0.64-1.03 deg; 1 branch (5.4 %, 3.1 deg) is reported out of bound."""
    population = plausible_cars(50, 2026)
    default = check_order(car, 3, 1)
    mag_only, phase_only = check_order(population[16], 3, 1), check_order(population[49], 3, 1)
    assert 0.005 < default.max_mag < 0.01 and 0.5 < default.max_phase_deg < 1.0
    assert default.within()
    assert 0.01 < mag_only.max_mag < 0.015 and mag_only.max_phase_deg < default.max_phase_deg + 0.1
    assert 1.0 < phase_only.max_phase_deg < 1.1 and phase_only.max_mag < default.max_mag
    assert not mag_only.within() and not phase_only.within()
    low = check_order(car, 1, 1)
    assert 0.05 < low.max_mag < 0.06 and not low.within()
    assert accuracy(car, branches=1).max_mag == pytest.approx(low.max_mag, rel=1e-6)
    with pytest.warns(AccuracyWarning, match=r"branches=1, segments=1 .* 5\.\d\d%"):
        hisride.lti(car, branches=1)


def test_explicit_too_low_order_warns_and_is_still_built(car):
    with pytest.warns(AccuracyWarning) as record:
        sys = hisride.lti(car, branches=0)
    msg = str(record[0].message)
    assert "typical" in msg and "branches=0" in msg and ENTRY.search(msg)
    assert sys.nstates == 22
    _quiet_lti(car, branches=3, segments=1)      # within the bound: no warning
    _quiet_lti(car, branches=4)                  # a missing segments takes its default


def test_no_order_meets_raises_a_model_error_naming_car_and_entry(car, monkeypatch):
    """30 m lines: the fluid columns resonate inside the band (c / 4L = 11 Hz);
    no pipe model up to the caps follows them."""
    v = long_lines(car, 30.0)
    with pytest.raises(hisride.ModelError) as info:
        hisride.lti(v)
    msg = str(info.value)
    assert "'lines-30m'" in msg and ENTRY.search(msg)
    assert 'method="exact"' in msg and 'method="quadrature"' in msg
    assert f"branches <= {order_mod.AUTO_MAX_BRANCHES}" in msg
    monkeypatch.setattr(order_mod, "_search", _no_search)
    with pytest.raises(hisride.ModelError, match="lines-30m"):
        vehicle_blocks(v)                        # the failure is cached too
    with pytest.warns(AccuracyWarning):          # an explicit order is still built
        assert hisride.lti(v, branches=3).nstates == 34


def _no_search(*args):
    raise AssertionError("the order search ran again")


def test_cap_error_names_the_worst_entry(cars, monkeypatch):
    """With the caps at the default order a car that needs more is refused,
    and the error names the entry that misses."""
    v = cars["valves_x0.01"]
    monkeypatch.setattr(order_mod, "AUTO_MAX_BRANCHES", 3)
    monkeypatch.setattr(order_mod, "AUTO_MAX_SEGMENTS", 1)
    acc = check_order(v, 3, 1)
    out, inp, mag, _ = acc.worst()
    with pytest.raises(hisride.ModelError) as info:
        lti_order(v)
    msg = str(info.value)
    assert f"{out}/{inp} ({mag:.2%}" in msg and "branches <= 3 and segments <= 1" in msg
    assert "'valves-x0.01'" in msg


def test_the_order_is_cached_per_vehicle_and_band(cars, monkeypatch):
    v = cars["valves_x0.01"]
    first = lti_order(v)
    assert hash(v) == hash(dataclasses.replace(v))
    monkeypatch.setattr(order_mod, "_search", _no_search)
    assert lti_order(dataclasses.replace(v)) is first          # equal vehicles hash alike
    for _ in range(3):
        assert hisride.lti(v).nstates == first.n_states          # no search per call
    with pytest.raises(AssertionError, match="ran again"):
        lti_order(v, (0.0, 10.0))                               # another band: a new search


def test_order_object_reports_what_was_built(cars):
    v = cars["two_accumulators"]                 # a pipe inside a branch
    o = lti_order(v)
    assert isinstance(o, LtiOrder)
    assert [p.path for p in o.pipes] == ["hydraulics.circuits[0].elements[1].elements[1]",
                                         "hydraulics.circuits[0].elements[2]",
                                         "hydraulics.circuits[1].elements[1].elements[1]",
                                         "hydraulics.circuits[1].elements[2]"]
    assert set(o.orders) == {p.path for p in o.pipes}
    assert o.worst.split("/")[1] in ("xi_l", "xi_r")
    assert lti_order(v.conventional(20e3, 1500.0)) is None   # exact: no order


def test_circuits_without_pipes_are_exact(car):
    """Valves, accumulators and chambers are lumped elements already: with no
    pipe the rational model is the exact one (to round-off)."""
    v = dataclasses.replace(car, name="no-pipes", hydraulics=car.hydraulics.map_elements(
        lambda e: hisride.Valve(1e7) if isinstance(e, hisride.Pipe) else e))
    o = lti_order(v)
    assert o.pipes == () and o.max_mag < 1e-8 and o.max_phase_deg < 1e-6
    # per circuit: two chambers and the accumulator, less the volume invariant
    assert _quiet_lti(v).nstates == o.n_states == 8 + 2 * 2


def test_frequency_domain_evaluation_is_the_state_space_response(cars, sample):
    """The selector evaluates candidates without a state space; that must be
    the built model's response (per-pipe orders, a pipe inside a branch, s = 0)."""
    f = np.linspace(0.0, 20.0, 101)
    for v, orders in ((cars["two_accumulators"],
                       {"hydraulics.circuits[0].elements[1].elements[1]": (1, 3),
                        "hydraulics.circuits[1].elements[2]": (5, 2)}),
                      (sample[3], {"hydraulics.circuits[0].elements[1]": (0, 4)})):
        t, h = rational_frf(v, f, 2, 1, orders)
        t_ss, h_ss = lti_frf(v, f, assemble(v, 2, 1, orders=orders))
        for approx, ref in ((t, t_ss), (h, h_ss)):      # per entry, relative to its peak
            err = np.max(np.abs(approx - ref), axis=0) / np.max(np.abs(ref), axis=0)
            assert err.max() < 1e-8, err.max()


def test_vehicle_blocks_default_is_the_auto_order(cars):
    v = cars["valves_x0.01"]
    his = vehicle_blocks(v)[1]
    assert his.nstates + 8 == hisride.lti(v).nstates == lti_order(v).n_states
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # explicit ints: unchecked, no warning
        assert vehicle_blocks(v, 0)[1].nstates == 14


def test_accuracy_without_an_order_checks_the_auto_model(cars):
    v = cars["valves_x0.01"]
    auto = accuracy(v, (0.0, 20.0))
    assert auto.within() and auto.n_states == lti_order(v).n_states
    assert not accuracy(v, (0.0, 20.0), branches=3, segments=1).within()


def test_tiny_band_is_not_blown_up(car):
    """Over 0-1e-6 Hz the accelerations (~f^2) and the cross-couplings of the
    rigid car vanish; normalised by their band maximum alone the round-off of
    the state space reads as 1000 %.  With the 0.1 % floor it is ~1e-9."""
    acc = accuracy(car, (0.0, 1e-6))
    assert acc.max_mag < 1e-6 and acc.max_phase_deg < 1e-3
    f, t_ex, h_ex, floor_t, floor_h = exact_reference(car, (0.0, 1e-6), 201)
    t, h = lti_frf(car, f, hisride.lti(car))
    assert entry_errors(h, h_ex)[0].max() > 1.0          # the unfloored metric
    assert entry_errors(h, h_ex, floor_h)[0].max() < 1e-6
    assert lti_order(car, (0.0, 1e-6)).n_states == 34


def test_floor_does_not_touch_bands_containing_0_to_20_hz(car):
    f, t_ex, h_ex, floor_t, floor_h = exact_reference(car, (0.0, 50.0), 401)
    assert floor_t is None and floor_h is None
    f, t_ex, h_ex, floor_t, floor_h = exact_reference(car, (5.0, 20.0), 401)
    assert np.all(floor_h < np.max(np.abs(h_ex), axis=0))   # binds nowhere on 5-20 Hz


@pytest.mark.parametrize("kwargs,field", [
    ({"branches": 2000}, "branches"), ({"branches": 17}, "branches"),
    ({"branches": -1}, "branches"), ({"branches": 2.0}, "branches"),
    ({"branches": True}, "branches"), ({"segments": 0}, "segments"),
    ({"segments": 17}, "segments"), ({"segments": "2"}, "segments"),
    ({"name": 5}, "name"), ({"name": ""}, "name"),
    ({"band_hz": (0.0, float("inf"))}, "band_hz"), ({"band_hz": (5.0, 1.0)}, "band_hz"),
])
def test_lti_limits(car, kwargs, field):
    with pytest.raises(hisride.ParameterError) as info:
        hisride.lti(car, **kwargs)
    assert info.value.field == field
    if field in ("branches", "segments", "name"):
        with pytest.raises(hisride.ParameterError) as info:
            assemble(car, **kwargs)
        assert info.value.field == field


def test_per_pipe_orders_are_validated(car):
    with pytest.raises(hisride.ParameterError, match="pipe path"):
        assemble(car, orders={"hydraulics.circuits[0].elements[0]": (3, 1)})   # a valve
    with pytest.raises(hisride.ParameterError, match="segments"):
        assemble(car, orders={"hydraulics.circuits[0].elements[1]": (3, 99)})


@pytest.mark.parametrize("v", ["typical", None, 3.0])
def test_lti_needs_a_vehicle(v):
    for build in (hisride.lti, assemble, vehicle_blocks, lti_order):
        with pytest.raises(hisride.ParameterError, match="must be a hisride Vehicle") as info:
            build(v)
        assert info.value.field == "v"


def test_names_python_control_rejects_are_made_safe(car):
    v = dataclasses.replace(car, name="car v1.2")
    sys = hisride.lti(v)
    assert sys.name == "car_v1_2"
    assert hisride.lti(car, name="a.b").name == "a_b"
    assert hisride.lti(v.conventional(20e3, 1500.0)).name == "car_v1_2-conventional"


def test_largest_explicit_order_is_bounded_in_time(car):
    """MAX_BRANCHES x MAX_SEGMENTS is the most an explicit order can ask for:
    it builds in seconds, not minutes."""
    from hisride.statespace import MAX_BRANCHES, MAX_SEGMENTS
    from hisride.hydraulics.rational import state_count
    assert 8 + state_count(car.hydraulics, MAX_BRANCHES, MAX_SEGMENTS) < 1200
    t0 = time.perf_counter()
    assert check_order(car, MAX_BRANCHES, 2).within()
    assert time.perf_counter() - t0 < 10
