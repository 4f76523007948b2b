"""The ride-handling trade-off (hisride.handling.tradeoff): the Pareto mask
against brute force, the families against the functions they are built
from (handling_table, car_rms_quadrature, the bounce equivalent), the
physics of the knobs, failures kept, the front comparison on hand-made
designs, the figure and the JSON."""
import json
from dataclasses import replace

import numpy as np
import pytest

import hisride
from hisride.car.io import preset
from hisride.car.ride import car_rms_quadrature
from hisride.errors import ConvergenceError, ParameterError
from hisride.handling import as_car, handling_table
from hisride.handling.tradeoff import (Design, Tradeoff, conventional_design, matched_bar_rate,
                                       pareto_mask, scaled_his, tradeoff)
from hisride.modes import car_fleet as car_fleet_module
from hisride.params import Valve

ROAD = hisride.Road()


@pytest.fixture(scope="module")
def half():
    return as_car(hisride.typical())


@pytest.fixture(scope="module")
def half_trade(half):
    # 2x2 HIS designs, 2x2 conventional ones (bar 0 and the matched bar among them)
    return tradeoff(half, gas_scales=(1.0, 2.0), valve_scales=(1.0, 2.0),
                    spring_scales=(0.7, 1.0), bar_rates=None)


@pytest.fixture(scope="module")
def full():
    return preset("full_car_roll_his")


@pytest.fixture(scope="module")
def full_trade(full):
    return tradeoff(full, gas_scales=(1.0, 2.0), valve_scales=(1.0,), spring_scales=(1.0,))


# --- pareto_mask ------------------------------------------------------------------


def _brute(x, y):
    n = len(x)
    return np.array([not any(x[j] <= x[i] and y[j] <= y[i] and (x[j] < x[i] or y[j] < y[i])
                             for j in range(n)) for i in range(n)], dtype=bool)


def test_pareto_mask_matches_brute_force_on_random_points():
    rng = np.random.default_rng(20261218)
    for trial in range(200):
        n = int(rng.integers(0, 40))
        x = rng.normal(size=n)
        y = -x + 0.3 * rng.normal(size=n) if trial % 2 else rng.normal(size=n)
        assert np.array_equal(pareto_mask(x, y), _brute(x, y))


def test_pareto_mask_matches_brute_force_on_ties():
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(1, 30))
        x = rng.integers(0, 4, n).astype(float)       # many equal x, equal y, equal points
        y = rng.integers(0, 4, n).astype(float)
        assert np.array_equal(pareto_mask(x, y), _brute(x, y))


def test_pareto_mask_keeps_equal_points_and_drops_the_dominated():
    assert pareto_mask([1.0, 1.0], [2.0, 2.0]).tolist() == [True, True]
    assert pareto_mask([1.0, 1.0], [2.0, 3.0]).tolist() == [True, False]
    assert pareto_mask([1.0, 2.0], [2.0, 2.0]).tolist() == [True, False]
    assert pareto_mask([], []).dtype == bool and pareto_mask([], []).size == 0
    assert pareto_mask([3.0, 2.0, 1.0], [1.0, 2.0, 3.0]).all()   # a strict trade-off


@pytest.mark.parametrize("x, y", [([1.0, np.nan], [1.0, 2.0]), ([1.0], [1.0, 2.0]),
                                  ([[1.0]], [[1.0]]), ([1.0, np.inf], [0.0, 0.0])])
def test_pareto_mask_refuses_bad_input(x, y):
    with pytest.raises(ParameterError):
        pareto_mask(x, y)


# --- the HIS family ---------------------------------------------------------------


def _valves_and_gas(car):
    valves, gas = [], []
    for net in car.hydraulics.circuits:
        for e in net.edges:
            valves += [v.resistance for v in e.elements if isinstance(v, Valve)]
        for t in net.taps:
            valves += [v.resistance for v in t.branch.elements if isinstance(v, Valve)]
            gas.append(t.branch.accumulator.gas_volume)
    return np.array(valves), np.array(gas)


def test_scaled_his_scales_every_valve_and_accumulator(full):
    r0, g0 = _valves_and_gas(full)
    assert r0.size == 10 and g0.size == 2          # 8 edge valves, 2 tap valves, 2 accumulators
    r1, g1 = _valves_and_gas(scaled_his(full, gas_scale=3.0, valve_scale=0.5))
    assert np.array_equal(r1, 0.5 * r0) and np.array_equal(g1, 3.0 * g0)
    assert scaled_his(full, 1.0, 1.0) is full
    with pytest.raises(ParameterError):
        scaled_his(full.without_hydraulics(), 2.0, 1.0)


@pytest.mark.parametrize("which", ["half", "full"])
def test_the_his_base_design_is_the_unmodified_car_exactly(which, half, full, half_trade,
                                                           full_trade):
    car, trade = (half, half_trade) if which == "half" else (full, full_trade)
    base = trade.base("his")
    assert base.params == {"gas_scale": 1.0, "valve_scale": 1.0}
    assert base.roll_gradient_deg_per_g == handling_table(car).roll_gradient_deg_per_g
    rms = car_rms_quadrature(car, ROAD, 20.0)
    assert base.bounce_acc_wk == rms["bounce_acc_wk"]
    assert base.tyre_force == max(rms[f"tyre_force_{c}"] for c in car.corner_names)


def test_more_gas_softens_the_his_car_in_roll(half):
    trade = tradeoff(half, gas_scales=(0.5, 1.0, 2.0, 4.0), valve_scales=(1.0,),
                     spring_scales=(1.0,), bar_rates=(0.0,))
    his = trade.family("his")
    roll = [d.roll_gradient_deg_per_g for d in his]
    assert all(d.ok for d in his) and np.all(np.diff(roll) > 0)
    stiff = [handling_table(scaled_his(half, d.params["gas_scale"], 1.0)).roll_stiffness["axle"]
             for d in his]
    assert np.all(np.diff(stiff) < 0)


def test_valves_leave_the_static_roll_gradient_alone(half_trade):
    # the valves are resistances: they carry no static load
    for g in (1.0, 2.0):
        rows = [d for d in half_trade.family("his") if d.params["gas_scale"] == g]
        assert rows[0].roll_gradient_deg_per_g == pytest.approx(rows[1].roll_gradient_deg_per_g,
                                                                rel=1e-10)
        assert rows[0].bounce_acc_wk != rows[1].bounce_acc_wk


# --- the conventional family ------------------------------------------------------


def test_the_conventional_family_starts_from_the_bounce_equivalent(half, half_trade):
    eq = car_fleet_module.car_fleet(half).equivalents["equivalent_bounce"].car
    d = next(d for d in half_trade.family("conventional")
             if d.params == {"spring_scale": 1.0, "bar_rate": 0.0})
    assert d.roll_gradient_deg_per_g == handling_table(eq).roll_gradient_deg_per_g
    rms = car_rms_quadrature(eq, ROAD, 20.0)
    assert d.bounce_acc_wk == pytest.approx(rms["bounce_acc_wk"], rel=1e-12)
    assert d.tyre_force == pytest.approx(max(rms["tyre_force_left"], rms["tyre_force_right"]),
                                         rel=1e-12)


def test_the_default_bars_bracket_the_his_roll_gradient(half_trade):
    b = half_trade.bar_rate_matched
    assert b > 0
    rates = sorted({d.params["bar_rate"] for d in half_trade.family("conventional")})
    assert rates == pytest.approx([0.0, 0.5 * b, b, 2.0 * b], rel=1e-15)
    his, conv = half_trade.base("his"), half_trade.base("conventional")
    assert conv.params["spring_scale"] == 1.0 and conv.params["bar_rate"] == b
    assert conv.roll_gradient_deg_per_g == pytest.approx(his.roll_gradient_deg_per_g, rel=1e-8)


def test_a_stiffer_bar_lowers_the_roll_gradient_and_leaves_the_heave_alone(half):
    rates = (0.0, 5e3, 2e4, 8e4, 3.2e5)
    trade = tradeoff(half, gas_scales=(1.0,), valve_scales=(1.0,), spring_scales=(1.0,),
                     bar_rates=rates)
    conv = trade.family("conventional")
    assert [d.params["bar_rate"] for d in conv] == list(rates)
    roll = np.array([d.roll_gradient_deg_per_g for d in conv])
    assert np.all(np.diff(roll) < 0)
    # a bar twists with roll only: a symmetric car's heave does not see it
    heave = np.array([d.bounce_acc_wk for d in conv])
    assert np.ptp(heave) <= 1e-9 * heave.max()


def test_softer_springs_ride_better_and_roll_more(half_trade):
    conv = {(d.params["spring_scale"], d.params["bar_rate"]): d
            for d in half_trade.family("conventional")}
    for b in {k[1] for k in conv}:
        soft, base = conv[(0.7, b)], conv[(1.0, b)]
        assert soft.bounce_acc_wk < base.bounce_acc_wk
        assert soft.roll_gradient_deg_per_g > base.roll_gradient_deg_per_g


def test_full_car_bars_on_both_axles_and_the_matched_bar(full, full_trade):
    eq = car_fleet_module.car_equivalent(full, "bounce").car
    car = conventional_design(eq, 1.0, 1234.0)
    assert sorted(b.corners for b in car.anti_roll_bars) == [("fl", "fr"), ("rl", "rr")]
    assert all(b.stiffness == 1234.0 for b in car.anti_roll_bars)
    assert conventional_design(eq, 1.0, 0.0).anti_roll_bars == ()
    his = full_trade.base("his")
    b = matched_bar_rate(eq, his.roll_gradient_deg_per_g)
    assert b == full_trade.bar_rate_matched
    assert handling_table(conventional_design(eq, 1.0, b)).roll_gradient_deg_per_g == \
        pytest.approx(his.roll_gradient_deg_per_g, rel=1e-8)
    assert len(full_trade.family("his")) == 2 and len(full_trade.family("conventional")) == 4
    assert all(d.ok for d in full_trade.designs)
    # no bar can make the bounce equivalent roll more than it does without one
    assert matched_bar_rate(eq, 1e3) is None


# --- failures are kept ------------------------------------------------------------


def test_failing_designs_are_recorded_with_their_error(half):
    # gas x2e4 leaves the accumulator's range; springs x0.01 without a bar
    # cannot hold the body up against gravity in a turn
    trade = tradeoff(half, gas_scales=(1.0, 2e4), valve_scales=(1.0,),
                     spring_scales=(0.01, 1.0), bar_rates=(0.0,))
    assert len(trade.designs) == 4
    bad = {d.label: d for d in trade.failed()}
    assert set(bad) == {"gas x20000, valves x1", "springs x0.01, bar 0 kN/m"}
    assert bad["gas x20000, valves x1"].error.startswith("ParameterError: ")
    assert "gas_volume" in bad["gas x20000, valves x1"].error
    assert bad["springs x0.01, bar 0 kN/m"].error.startswith("ModelError: ")
    for d in bad.values():
        assert (d.roll_gradient_deg_per_g, d.bounce_acc_wk, d.tyre_force) == (None, None, None)
    assert all(d not in trade.pareto(d.family) for d in bad.values())
    assert json.dumps(trade.as_dict(), allow_nan=False)
    fig, axes = trade.plot()
    assert len(axes) == 2
    _close(fig)


def test_a_car_without_a_bounce_equivalent_keeps_its_conventional_designs(half, monkeypatch):
    def refuse(car, mode, modes=None):
        raise ConvergenceError("no bounce equivalent (test)")
    monkeypatch.setattr(car_fleet_module, "car_equivalent", refuse)
    trade = tradeoff(half, gas_scales=(1.0,), valve_scales=(1.0,), spring_scales=(0.7, 1.0))
    conv = trade.family("conventional")
    assert len(conv) == 2 and all(not d.ok for d in conv)
    assert all("no bounce equivalent (test)" in d.error for d in conv)
    assert all(d.params["bar_rate"] is None for d in conv)
    assert trade.bar_rate_matched is None and trade.family("his")[0].ok
    d = trade.dominates()
    assert d["his_dominates"] is None and d["shared_range_deg_per_g"] is None
    assert json.dumps(trade.as_dict(), allow_nan=False)


# --- comparing the fronts (hand-made designs) ---------------------------------------


def _trade(his, conv):
    designs = [Design("his", f"h{i}", {}, x, y, y) for i, (x, y) in enumerate(his)]
    designs += [Design("conventional", f"c{i}", {}, x, y, y) for i, (x, y) in enumerate(conv)]
    return Tradeoff(20.0, ROAD, tuple(designs))


def test_pareto_sorts_the_front_by_roll_gradient():
    t = _trade([(3.0, 1.0), (1.0, 3.0), (2.0, 2.0), (2.5, 2.5)], [(1.0, 1.0)])
    assert [d.label for d in t.pareto("his")] == ["h1", "h2", "h0"]
    assert [d.label for d in t.pareto("his", "tyre_force")] == ["h1", "h2", "h0"]


def test_pareto_ties_rounding_noise():
    t = _trade([(1.0, 2.0), (2.0, 2.0 * (1 - 1e-13)), (3.0, 1.0)], [(1.0, 1.0)])
    assert [d.label for d in t.pareto("his")] == ["h0", "h2"]


def test_dominates_when_the_his_front_is_lower_everywhere():
    t = _trade([(1.0, 1.0), (2.0, 0.5)], [(1.5, 1.2), (3.0, 0.6)])
    d = t.dominates()
    assert d["his_dominates"] is True and d["conventional_dominates"] is False
    assert d["range_deg_per_g"] == [1.0, 3.0] and d["shared_range_deg_per_g"] == [1.5, 2.0]
    assert d["his_better_deg_per_g"] == [[1.0, 3.0]] and d["conventional_better_deg_per_g"] == []
    assert d["fraction_range_his_better"] == 1.0
    assert [p["label"] for p in d["conventional_beaten_by_his"]] == ["c0", "c1"]
    assert d["fraction_conventional_beaten"] == 1.0
    assert d["fraction_conventional_beaten_shared"] == 1.0     # c0 in [1.5, 2]
    assert d["his_beaten_by_conventional"] == [] and d["fraction_his_beaten"] == 0.0


def test_dominates_on_crossing_fronts():
    t = _trade([(1.0, 1.0), (3.0, 0.9)], [(2.0, 0.8), (4.0, 0.7)])
    d = t.dominates()
    assert d["his_dominates"] is False and d["conventional_dominates"] is False
    assert d["his_better_deg_per_g"] == [[1.0, 2.0]]          # only the HIS rolls so little
    assert d["conventional_better_deg_per_g"] == [[2.0, 4.0]]
    assert d["fraction_range_his_better"] == pytest.approx(1 / 3)
    assert [p["label"] for p in d["his_beaten_by_conventional"]] == ["h1"]
    assert d["conventional_beaten_by_his"] == []


def test_dominates_without_shared_roll_gradients_and_without_a_family():
    d = _trade([(1.0, 1.0)], [(2.0, 0.5)]).dominates()
    assert d["shared_range_deg_per_g"] is None
    assert d["fraction_conventional_beaten_shared"] is None
    assert d["his_better_deg_per_g"] == [[1.0, 2.0]]
    assert d["conventional_better_deg_per_g"] == [[2.0, 2.0]]   # from 2 deg/g on
    empty = Tradeoff(20.0, ROAD, (Design("his", "h", {}, 1.0, 1.0, 1.0),)).dominates()
    assert empty["his_dominates"] is None and empty["range_deg_per_g"] is None


def test_design_refuses_incoherent_fields():
    with pytest.raises(ParameterError):
        Design("hydragas", "x", {}, 1.0, 1.0, 1.0)
    with pytest.raises(ParameterError):
        Design("his", "x", {}, 1.0, None, 1.0)                 # no error, a number missing
    with pytest.raises(ParameterError):
        Design("his", "x", {}, float("nan"), 1.0, 1.0)
    with pytest.raises(ParameterError):
        Design("his", "x", {}, 1.0, 1.0, 1.0, "failed")         # an error with numbers
    assert not Design("his", "x", {}, None, None, None, "ModelError: unstable").ok


# --- the figure and the JSON --------------------------------------------------------


def _close(fig):
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_plot_has_two_panels(half_trade):
    fig, axes = half_trade.plot()
    assert len(axes) == 2
    assert axes[0].get_xlabel().startswith("roll gradient")
    assert "tyre" in axes[1].get_ylabel()
    _close(fig)


def test_as_dict_is_json_without_nan(half_trade, full_trade):
    for trade in (half_trade, full_trade):
        d = trade.as_dict()
        back = json.loads(json.dumps(d, allow_nan=False))
        assert len(back["designs"]) == len(trade.designs)
        assert back["speed"] == 20.0 and back["road"] == ROAD.as_dict()
        assert back["base"] == {"his": "gas x1, valves x1",
                                "conventional": trade.base("conventional").label}
        assert set(back["dominates"]) == {"bounce_acc_wk", "tyre_force"}
        assert back["pareto"]["his"]["bounce_acc_wk"] == \
            [x.label for x in trade.pareto("his")]


# --- arguments ----------------------------------------------------------------------


def test_progress_is_reported_per_design(half, capsys):
    calls = []
    trade = tradeoff(half, gas_scales=(1.0,), valve_scales=(1.0,), spring_scales=(1.0,),
                     bar_rates=(0.0, 1e4), progress=lambda k, n, d: calls.append((k, n, d.label)))
    assert [(k, n) for k, n, _ in calls] == [(1, 3), (2, 3), (3, 3)]
    assert [c[2] for c in calls] == [d.label for d in trade.designs]
    tradeoff(half, gas_scales=(1.0,), valve_scales=(1.0,), spring_scales=(1.0,),
             bar_rates=(0.0,), progress=True)
    err = capsys.readouterr().err
    assert err.count("hisride tradeoff: [") == 2


@pytest.mark.parametrize("kwargs", [
    dict(gas_scales=()), dict(gas_scales=(0.0,)), dict(valve_scales=(-1.0,)),
    dict(spring_scales=("a",)), dict(spring_scales=(1.0, 1.0)), dict(bar_rates=(-1.0,)),
    dict(bar_rates=(float("nan"),)), dict(gas_scales=2.0), dict(gas_scales=(10 ** 400,)),
    dict(bar_rates=(1e15,)), dict(speed=-1.0),
    dict(road="C"), dict(band_hz=(0.0, np.inf)), dict(progress="yes"), dict(rtol=1.0)])
def test_bad_arguments_raise_parameter_errors(half, kwargs):
    with pytest.raises(ParameterError):
        tradeoff(half, **kwargs)


def test_a_car_needs_hydraulics_and_a_cg_height(half):
    with pytest.raises(ParameterError, match="hydraulics"):
        tradeoff(half.without_hydraulics())
    with pytest.raises(ParameterError, match="cg_height"):
        tradeoff(replace(half, body=replace(half.body, cg_height=None)))
    with pytest.raises(ParameterError):
        tradeoff("typical")


def test_bad_family_or_axis(half_trade):
    with pytest.raises(ParameterError):
        half_trade.family("hydragas")
    with pytest.raises(ParameterError):
        half_trade.pareto("his", y="roll_acc_we")
    with pytest.raises(ParameterError):
        half_trade.dominates(y="deflection")
