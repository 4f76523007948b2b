"""The batched evaluator of corner-form cars (issue 13 on full cars) against the
reference per-design loop.

Tolerances: both evaluators meet rtol = 1e-3 on every RMS (the batched one by
its nested Gauss-Kronrod estimate, the reference by adaptive quadrature), so
they agree within 2e-3 (measured ~4e-6); the static stiffness is the same
linear algebra, to rounding.
"""
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hisride
from hisride.car.ride import car_rms_keys
from hisride.errors import ParameterError
from hisride.sweep.batch.car import batchable, evaluate_car
from hisride.sweep.reference import evaluate_reference

from plausible import plausible_full_car

ROAD = hisride.Road()
SPEEDS = (10.0, 30.0)
EDGE_R = "hydraulics.circuits[*].edges[*].elements[0].resistance"
TAP_R = "hydraulics.circuits[*].taps[0].elements[0].resistance"
GAS = "hydraulics.circuits[*].taps[0].accumulator.gas_volume"


def _box(rng, lo, hi, n, log):
    """n random rows in the box plus its two extreme corners."""
    u = np.vstack([np.zeros(len(lo)), np.ones(len(lo)), rng.uniform(size=(n, len(lo)))])
    return np.column_stack([a * (b / a) ** u[:, j] if lg else a + (b - a) * u[:, j]
                            for j, (a, b, lg) in enumerate(zip(lo, hi, log))])


def _agree(batch, ref, rtol=2e-3):
    assert list(batch.error) == list(ref.error)
    for key, col in ref.columns.items():
        ok = np.isfinite(col)
        np.testing.assert_allclose(batch.columns[key][ok], col[ok], rtol=rtol, err_msg=key)
    assert np.all(batch.error_estimate[batch.ok] <= 1e-3)


def test_full_his_car_hydraulics_and_mechanics_match_the_reference():
    car = hisride.preset("full_car_roll_his")
    paths = [EDGE_R, TAP_R, GAS, "corners[*].spring_stiffness", "body.mass",
             "corners[2].damper", "body.pitch_inertia"]
    vals = _box(np.random.default_rng(4), [1e7, 1e7, 2e-4, 8e3, 900.0, 0.0, 1200.0],
                [1e9, 1e9, 4e-3, 3e4, 1500.0, 3000.0, 2600.0], 5,
                [True, True, True, False, False, False, False])
    keys = car_rms_keys(car)
    batch = evaluate_car(car, paths, vals, SPEEDS, keys)
    ref = evaluate_reference(car, paths, vals, SPEEDS, keys, (0.0, 20.0), ROAD)
    _agree(batch, ref)
    assert batch.panels.min() >= 11          # the base grid, more where refined


def test_one_edge_one_tap_and_a_precharge():
    # single elements, so that an edge or tap taken for another would show
    car = hisride.preset("full_car_roll_his")
    paths = ["hydraulics.circuits[0].edges[1].elements[0].resistance",
             "hydraulics.circuits[1].taps[0].accumulator.pressure",
             "hydraulics.circuits[1].edges[3].elements[0].resistance"]
    vals = _box(np.random.default_rng(6), [2e7, 8e5, 2e7], [8e8, 3e6, 8e8], 2,
                [True, False, True])
    keys = ["bounce_acc_wk", "roll_acc_we", "pitch_acc_we", "tyre_force_rl", "deflection_fr"]
    _agree(evaluate_car(car, paths, vals, SPEEDS, keys),
           evaluate_reference(car, paths, vals, SPEEDS, keys, (0.0, 20.0), ROAD))


def test_line_sizes_pipe_lengths_and_diameters():
    car = hisride.preset("full_car_roll_his")
    pipe = "hydraulics.circuits[*].edges[{}].elements[1].{}"
    paths = [pipe.format("*", "diameter"), pipe.format(1, "length"),
             "hydraulics.circuits[0].edges[0].elements[1].length"]
    vals = _box(np.random.default_rng(7), [0.012, 0.5, 0.4], [0.032, 3.0, 2.5], 3,
                [True, True, True])
    keys = ["bounce_acc_wk", "roll_acc_we", "pitch_acc_we", "tyre_force_fl", "deflection_rr"]
    batch = evaluate_car(car, paths, vals, SPEEDS, keys)
    _agree(batch, evaluate_reference(car, paths, vals, SPEEDS, keys, (0.0, 20.0), ROAD))


def test_cylinders_bore_rod_and_chambers():
    car = hisride.preset("full_car_roll_his")
    cyl = "hydraulics.cylinders.{}.{}"
    paths = [[cyl.format(c, "bore") for c in ("fl", "fr", "rl", "rr")], cyl.format("rl", "rod"),
             cyl.format("fr", "volume_lower")]
    vals = np.vstack([_box(np.random.default_rng(8), [0.035, 0.015, 1e-4], [0.065, 0.03, 4e-4],
                           2, [False, False, True]),
                      [[0.035, 0.04, 2e-4]]])        # rod wider than the bore
    keys = ["bounce_acc_wk", "roll_acc_we", "pitch_acc_we", "tyre_force_rl", "deflection_fr"]
    batch = evaluate_car(car, paths, vals, SPEEDS, keys)
    assert "cylinders.rl.rod" in batch.error[-1] and "bore" in batch.error[-1]
    _agree(batch, evaluate_reference(car, paths, vals, SPEEDS, keys, (0.0, 20.0), ROAD))


def test_a_precharged_accumulator_and_its_limit():
    from hisride.sweep.paths import build, vehicle_dict
    data = vehicle_dict(hisride.preset("full_car_roll_his"))
    for circuit in data["hydraulics"]["circuits"]:
        circuit["taps"][0]["accumulator"] = {"pressure": 1.5e6, "polytropic_index": 1.4,
                                             "precharge_pressure": 1.0e6,
                                             "precharge_volume": 2.0e-3}
    car = build(data)
    path = "hydraulics.circuits[*].taps[0].accumulator.precharge_pressure"
    vals = np.array([[0.6e6], [1.4e6], [1.6e6]])     # the last above the static pressure
    keys = ["bounce_acc_wk", "roll_acc_we"]
    batch = evaluate_car(car, [path], vals, SPEEDS, keys)
    assert "precharge_pressure" in batch.error[2] and "static pressure" in batch.error[2]
    ref = evaluate_reference(car, [path], vals[:2], SPEEDS, keys, (0.0, 20.0), ROAD)
    for key, col in ref.columns.items():
        np.testing.assert_allclose(batch.columns[key][:2], col, rtol=2e-3, err_msg=key)


def test_conventional_full_car_with_bars_and_tyres():
    car = hisride.preset("full_car_conventional")
    paths = ["anti_roll_bars[*].stiffness", "corners[*].tyre_stiffness",
             "corners[0].tyre_damping", "corners[3].unsprung_mass", "body.roll_inertia"]
    vals = _box(np.random.default_rng(5), [0.0, 1.2e5, 0.0, 25.0, 300.0],
                [4e4, 3e5, 800.0, 70.0, 900.0], 3, [False] * 5)
    keys = ["bounce_acc_wk", "roll_acc_we", "pitch_acc", "tyre_force_rr", "deflection_fl",
            "point_acc_wk_driver"]
    _agree(evaluate_car(car, paths, vals, SPEEDS, keys),
           evaluate_reference(car, paths, vals, SPEEDS, keys, (0.0, 20.0), ROAD))


def test_an_output_cancelled_by_symmetry_converges_on_its_floor():
    # identical tracks under a mirror-symmetric car: no roll at all
    car = hisride.preset("full_car_roll_his")
    road = replace(ROAD, coherence="full")
    vals = np.array([[1.2e4], [2.4e4]])
    batch = evaluate_car(car, ["corners[*].spring_stiffness"], vals, SPEEDS,
                         ["roll_acc_we", "bounce_acc_wk"], road=road)
    assert all(e is None for e in batch.error) and np.all(batch.panels == 11)
    assert np.all(batch.columns["roll_acc_we@10"] < 1e-9 * batch.columns["bounce_acc_wk@10"])


def test_invalid_rows_name_their_field_and_the_rest_are_evaluated():
    car = hisride.preset("full_car_roll_his")
    vals = np.array([[1200.0], [-5.0], [1300.0]])
    batch = evaluate_car(car, ["body.mass"], vals, SPEEDS, ["bounce_acc_wk"])
    assert batch.error[0] is None and batch.error[2] is None
    assert "body.mass" in batch.error[1] and "-5" in batch.error[1]
    assert np.isnan(batch.columns["bounce_acc_wk@10"][1])
    assert np.isnan(batch.columns["roll_stiffness"][1]) and batch.columns["roll_stiffness"][0] > 0


def test_paths_it_does_not_batch_go_to_the_reference():
    car = hisride.preset("full_car_roll_his")
    path = "hydraulics.fluid.bulk_modulus"
    assert not batchable(car, [path]) and batchable(car, ["corners[0].damper"])
    vals = np.array([[1.2e9], [1.8e9]])
    got = evaluate_car(car, [path], vals, SPEEDS, ["bounce_acc_wk"])
    ref = evaluate_reference(car, [path], vals, SPEEDS, ["bounce_acc_wk"], (0.0, 20.0), ROAD)
    for key in ref.columns:
        np.testing.assert_array_equal(got.columns[key], ref.columns[key])


def test_calls_are_checked():
    car = hisride.preset("full_car_roll_his")
    with pytest.raises(ParameterError, match="outputs"):
        evaluate_car(car, ["body.mass"], [[1200.0]], SPEEDS, ["tyre_force_left"])
    with pytest.raises(ParameterError, match="base"):
        evaluate_car(hisride.typical(), ["body.mass"], [[600.0]], SPEEDS, ["bounce_acc_wk"])
    with pytest.raises(ParameterError, match="path"):
        evaluate_car(car, ["corners[*].nothing"], [[1.0]], SPEEDS, ["bounce_acc_wk"])


def test_a_sweep_of_a_full_car_runs_on_it():
    from hisride.sweep.runner import default_evaluator
    assert default_evaluator(hisride.preset("full_car_hydragas")) is evaluate_car


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6))
def test_plausible_full_cars_match_the_reference(seed):
    # any plausible corner layout and circuit values; designs vary the affine
    # mechanics, every valve of the first circuit's first edge and its pipe
    car = plausible_full_car(np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 7)
    paths = ["corners[*].spring_stiffness", "body.mass"]
    lo = [0.5 * car.corners[0].spring_stiffness, 0.8 * car.body.mass]
    hi = [2.0 * car.corners[0].spring_stiffness, 1.25 * car.body.mass]
    if car.hydraulics is not None and car.hydraulics.circuits[0].edges:
        elements = car.hydraulics.circuits[0].edges[0].elements
        for k, e in enumerate(elements):
            name = "resistance" if hasattr(e, "resistance") else "length"
            x = getattr(e, name)
            paths.append(f"hydraulics.circuits[0].edges[0].elements[{k}].{name}")
            lo.append(0.5 * x)
            hi.append(2.0 * x)
    vals = np.array(lo) + (np.array(hi) - np.array(lo)) * rng.uniform(size=(2, len(lo)))
    keys = ["bounce_acc_wk", "roll_acc_we", "pitch_acc_we", f"tyre_force_{car.corners[0].name}"]
    _agree(evaluate_car(car, paths, vals, (15.0,), keys),
           evaluate_reference(car, paths, vals, (15.0,), keys, (0.0, 20.0), ROAD))


def test_independent_tracks_on_the_base_grid():
    car = hisride.preset("full_car_roll_his")
    road = replace(ROAD, coherence="none")
    vals = np.array([[1.2e4], [2.5e4]])
    keys = ["bounce_acc_wk", "tyre_force_fl", "deflection_rl"]
    batch = evaluate_car(car, ["corners[*].spring_stiffness"], vals, SPEEDS, keys, road=road)
    assert np.all(batch.panels == 11)                  # the f = t^2 panel: no refinement
    _agree(batch, evaluate_reference(car, ["corners[*].spring_stiffness"], vals, SPEEDS, keys,
                                     (0.0, 20.0), road))
