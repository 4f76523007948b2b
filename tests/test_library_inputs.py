"""Library entry points validate their arguments (issue 8, item 4)."""
import dataclasses
import math

import numpy as np
import pytest

import hisride
from hisride.ride import check_speeds


@pytest.mark.parametrize("call, field", [
    (lambda car: hisride.frf(None, [1.0]), "v"),
    (lambda car: hisride.output_frf("typical", [1.0]), "v"),
    (lambda car: hisride.frf(car, [1 + 1j]), "freqs_hz"),
    (lambda car: hisride.frf(car, "1,2"), "freqs_hz"),
    (lambda car: hisride.frf(car, np.zeros(hisride.vehicle.MAX_FREQS + 1)), "freqs_hz"),
    (lambda car: hisride.rms_quadrature(car, None, 10), "road"),
    (lambda car: hisride.rms_quadrature(car, hisride.Road(), 10, rtol=None), "rtol"),
    (lambda car: hisride.rms_quadrature(car, hisride.Road(), 10, rtol=math.nan), "rtol"),
    (lambda car: hisride.rms_quadrature(car, hisride.Road(), 1e300), "speed"),
    (lambda car: hisride.rms_quadrature(car, hisride.Road(), 1e-300), "speed"),
    (lambda car: hisride.rms_quadrature(car, hisride.Road(), math.nan), "speed"),
    (lambda car: hisride.rms_table(None, hisride.Road(), [10]), "vehicles"),
    (lambda car: hisride.rms_table({"his": None}, hisride.Road(), [10]), "vehicles['his']"),
    (lambda car: hisride.rms_table({"his": car}, hisride.Road(), 10), "speeds"),
    (lambda car: hisride.rms_table({"his": car}, hisride.Road(), [10, 10]), "speeds"),
    (lambda car: hisride.rms_table({"his": car}, hisride.Road(), [10], method="bogus"), "method"),
    (lambda car: hisride.rms_h2(None), "system"),
    (lambda car: hisride.simulate(car, hisride.Road(), 10, 1.0, 100.0, rng=1), "rng"),
    (lambda car: hisride.Road(c=1e300), "Road.c"),
    (lambda car: hisride.exact_modes(None), "v"),
    (lambda car: hisride.fleet(car, method="bogus"), "method"),
    (lambda car: hisride.equivalent(car, "roll", tol=None), "tol"),
])
def test_bad_arguments_raise_parameter_error_naming_them(car, call, field):
    with pytest.raises(hisride.ParameterError) as err:
        call(car)
    assert err.value.field == field


def test_fractional_speeds_and_dotted_names_work_with_h2(car):
    """python-control refuses '.' in system names: 12.5 m/s and 'car v1.2' used to fail."""
    v = dataclasses.replace(car, name="car v1.2")
    table = hisride.rms_table({"car v1.2": v}, hisride.Road(), [12.5], method="h2")
    quad = hisride.rms_quadrature(v, hisride.Road(), 12.5)
    got = table.values["car v1.2"][12.5]
    for key in ("bounce_acc_wk", "tyre_force_left"):
        assert got[key] == pytest.approx(quad[key], rel=0.01)


def test_speeds_are_checked_as_a_sequence():
    assert check_speeds([10, 12.5]) == (10.0, 12.5)
    with pytest.raises(hisride.ParameterError, match="at least one"):
        check_speeds([])


def test_an_absurd_but_valid_car_fails_with_a_hisride_error(car):
    """10 m bores are inside the plausibility bounds; the mode search must end in
    hisride's own error (or a result), never numpy's LinAlgError or a warning."""
    h = car.hydraulics
    big = dataclasses.replace(h.cylinder_left, bore=10.0)
    v = dataclasses.replace(car, hydraulics=dataclasses.replace(h, cylinder_left=big,
                                                                cylinder_right=big))
    with pytest.raises(hisride.ConvergenceError, match="linear algebra"):
        hisride.fleet(v)


def test_long_values_are_cut_in_error_messages(car):
    with pytest.raises(hisride.ParameterError) as err:
        hisride.rms_table({"his": car}, hisride.Road(), list(range(1000)) + [1e300])
    assert len(str(err.value)) < 300


def test_band_gramian_refuses_non_finite_matrices():
    from hisride.ride import band_gramian
    a = -np.eye(2)
    with pytest.raises(hisride.ModelError, match="not finite"):
        band_gramian(a, np.full((2, 1), 1e160), (0.0, 20.0))
    with pytest.raises(hisride.ModelError, match="not finite"):
        band_gramian(np.array([[np.nan, 0], [0, -1.0]]), np.ones((2, 1)), (0.0, 20.0))
