"""The batched ride-table evaluator (hisride.sweep.batch, issue 13 item 1)
against the per-design reference, hisride.rms_quadrature."""

import dataclasses
import itertools

import numpy as np
import pytest

import hisride
from hisride.errors import ParameterError
from hisride.sweep.batch import DEFAULT_OUTPUTS, BatchResult, evaluate
from hisride.sweep.paths import apply, build, vehicle_dict

A = "hydraulics.circuits[*]"
SPEEDS = (10.0, 30.0)
# valves (both cylinder ends separately), accumulator, springs: roll zeta from
# about 0.01 (every valve at 1e7) to overdamped inside this box
BOX = {
    f"{A}.elements[2].accumulator.gas_volume": (2e-4, 4e-3),
    f"{A}.elements[0].resistance": (1e7, 1e9),
    f"{A}.elements[4].resistance": (1e7, 1e9),
    f"{A}.elements[2].elements[0].resistance": (1e7, 1e9),
}


def _designs(box, n_random, rng, corners=True):
    lo, hi = (np.array(x, dtype=float) for x in zip(*box.values()))
    rows = [np.array(c) for c in itertools.product(*zip(lo, hi))] if corners else []
    rows += list(lo * (hi / lo) ** rng.random((n_random, lo.size)))
    return list(box), np.array(rows)


def _worst_vs_quadrature(base, paths, values, res, outputs=DEFAULT_OUTPUTS, speeds=SPEEDS,
                         road=None):
    data = vehicle_dict(base)
    worst = 0.0
    for i, row in enumerate(values):
        assert res.error[i] is None, res.error[i]
        v = build(apply(data, paths, row))
        for speed in speeds:
            ref = hisride.rms_quadrature(v, road or hisride.Road(), speed)
            for o in outputs:
                worst = max(worst, abs(res.columns[f"{o}@{speed:g}"][i] / ref[o] - 1))
    return worst


def test_random_designs_and_box_corners_match_quadrature():
    rng = np.random.default_rng(20261218)
    paths, values = _designs(BOX, 8, rng)                     # 16 corners + 8 random
    res = evaluate(hisride.typical(), paths, values, speeds=SPEEDS)
    assert isinstance(res, BatchResult)
    assert sorted(res.columns) == sorted([f"{o}@{s:g}" for o in DEFAULT_OUTPUTS for s in SPEEDS]
                                         + ["roll_stiffness", "bounce_stiffness"])
    assert np.all(res.error_estimate <= 1e-3)
    assert _worst_vs_quadrature(hisride.typical(), paths, values, res) < 1e-2
    # the batch is far better than its 1 % contract: the estimate is conservative
    assert _worst_vs_quadrature(hisride.typical(), paths, values[:4], res) < 1e-3


def test_every_output_and_the_pipes_varying():
    rng = np.random.default_rng(7)
    box = {f"{A}.elements[1].length": (0.3, 4.0), f"{A}.elements[3].diameter": (0.008, 0.03),
           "hydraulics.fluid.viscosity": (1e-5, 1e-4), "body.mass": (450.0, 800.0)}
    paths, values = _designs(box, 2, rng, corners=False)
    values = np.vstack([values, [0.3, 0.008, 1e-4, 800.0]])   # thin, viscous
    res = evaluate(hisride.typical(), paths, values, outputs=hisride.RMS_KEYS)
    assert _worst_vs_quadrature(hisride.typical(), paths, values, res,
                                outputs=hisride.RMS_KEYS) < 1e-2


def test_asymmetric_car_takes_the_general_solve():
    v = hisride.typical()
    base = dataclasses.replace(v, right=dataclasses.replace(v.right, spring_stiffness=21000.0,
                                                            unsprung_mass=52.0))
    assert not base.is_symmetric
    paths = ["hydraulics.circuits[0].elements[2].accumulator.gas_volume", "left.tyre_damping",
             "hydraulics.circuits[1].elements[0].resistance", "body.half_spacing"]
    values = np.array([[4e-4, 100.0, 1e8, 0.75], [2e-3, 400.0, 6e8, 0.6], [8e-4, 0.0, 3e7, 0.9]])
    res = evaluate(base, paths, values, outputs=hisride.RMS_KEYS)
    assert _worst_vs_quadrature(base, paths, values, res, outputs=hisride.RMS_KEYS) < 1e-2
    # a left-only change makes the typical car asymmetric too
    res = evaluate(v, ["left.spring_stiffness"], [[12000.0], [30000.0]])
    assert _worst_vs_quadrature(v, ["left.spring_stiffness"], [[12000.0], [30000.0]], res) < 1e-2


def test_lightly_damped_design_is_refined_and_still_accurate():
    paths = [f"{A}.elements[0].resistance", f"{A}.elements[4].resistance",
             f"{A}.elements[2].elements[0].resistance", f"{A}.elements[2].accumulator.gas_volume"]
    values = np.array([[1.5e8, 1.5e8, 1.2e8, 8e-4],   # the typical car
                       [1e7, 1e7, 1e7, 2e-4]])        # roll zeta ~ 0.01, bounce ~ 0.02
    data = vehicle_dict(hisride.typical())
    modes = hisride.exact_modes(build(apply(data, paths, values[1])))
    assert modes.roll.zeta < 0.015 and modes.bounce.zeta < 0.025
    res = evaluate(hisride.typical(), paths, values)
    assert res.panels[1] > res.panels[0]            # refined where the peak is
    assert res.error_estimate[1] <= 1e-3
    assert _worst_vs_quadrature(hisride.typical(), paths, values, res) < 1e-2


def test_invalid_designs_are_error_rows_not_exceptions():
    paths = ["hydraulics.cylinders.left.rod", "body.mass", f"{A}.elements[0].resistance"]
    values = np.array([[0.025, 600.0, 1.5e8],     # fine
                       [0.06, 600.0, 1.5e8],      # rod >= bore
                       [0.025, -1.0, 1.5e8],      # out of FIELD_BOUNDS
                       [0.025, 600.0, np.nan],    # not a number
                       [0.02, 650.0, 2e8]])       # fine
    res = evaluate(hisride.typical(), paths, values)
    assert len(res) == 5 and res.error.dtype == object
    assert res.error[0] is None and res.error[4] is None
    assert "hydraulics.cylinders.left.rod" in res.error[1] and "bore" in res.error[1]
    assert res.error[2].startswith("body.mass = -1.0: must be")
    assert "hydraulics.circuits[0].elements[0].resistance" in res.error[3]
    for key, col in res.columns.items():
        assert np.all(np.isfinite(col[[0, 4]])), key
        assert np.all(np.isnan(col[1:4])), key
    assert list(res.ok) == [True, False, False, False, True]
    # the same messages as hisride's own checks
    data = vehicle_dict(hisride.typical())
    with pytest.raises(ParameterError) as info:
        build(apply(data, paths, values[1]))
    assert str(info.value) == res.error[1]


def test_result_does_not_depend_on_chunking():
    rng = np.random.default_rng(3)
    box = dict(BOX, **{"left.spring_stiffness": (8e3, 3e4), "body.mass": (450.0, 800.0)})
    paths, values = _designs(box, 150, rng, corners=False)
    values[::3, 4] = 16000.0                        # a mix of symmetric and asymmetric rows
    whole = evaluate(hisride.typical(), paths, values)
    for chunk in (1, 7, 64):
        part = evaluate(hisride.typical(), paths, values, chunk=chunk)
        for key, col in whole.columns.items():
            np.testing.assert_allclose(part.columns[key], col, rtol=1e-12, atol=0, err_msg=key)
        np.testing.assert_array_equal(part.panels, whole.panels)
    # nor on the rest of the batch
    alone = evaluate(hisride.typical(), paths, values[5:6])
    for key, col in whole.columns.items():
        np.testing.assert_allclose(alone.columns[key], col[5:6], rtol=1e-12, atol=0)


def test_static_stiffness_columns_match_hisride_stiffness():
    rng = np.random.default_rng(11)
    box = {f"{A}.elements[2].accumulator.gas_volume": (2e-4, 4e-3),
           "hydraulics.cylinders.right.bore": (0.04, 0.07), "left.spring_stiffness": (0.0, 3e4),
           "body.half_spacing": (0.5, 0.9), f"{A}.elements[1].length": (0.3, 3.0)}
    lo, hi = (np.array(x) for x in zip(*box.values()))
    values = lo + (hi - lo) * rng.random((6, lo.size))
    res = evaluate(hisride.typical(), list(box), values)
    data = vehicle_dict(hisride.typical())
    for i, row in enumerate(values):
        k = hisride.stiffness(build(apply(data, list(box), row)))
        assert res.columns["bounce_stiffness"][i] == pytest.approx(k["bounce"], rel=1e-9)
        assert res.columns["roll_stiffness"][i] == pytest.approx(k["roll"], rel=1e-9)


def test_malformed_calls_raise():
    v = hisride.typical()
    with pytest.raises(ParameterError, match="no 'wings'"):
        evaluate(v, ["body.wings"], [[1.0]])
    with pytest.raises(ParameterError, match="outputs"):
        evaluate(v, ["body.mass"], [[600.0]], outputs=("comfort",))
    with pytest.raises(ParameterError, match="shape"):
        evaluate(v, ["body.mass", "left.damper"], [[600.0]])
    with pytest.raises(ParameterError, match="half-car"):
        evaluate(hisride.preset("full_car_roll_his"), ["body.mass"], [[600.0]])
    empty = evaluate(v, ["body.mass"], np.empty((0, 1)))
    assert len(empty) == 0 and empty.columns["roll_stiffness"].shape == (0,)
