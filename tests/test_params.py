"""Parameters: validation, TOML round trip, the canonical vehicle."""
import dataclasses
import math

import pytest

import hisride
from hisride.io import vehicle_from_dict, vehicle_to_toml
from hisride.params import Accumulator, Body, Branch, Circuit, Corner, Cylinder, Fluid, Pipe, Port, Valve

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib


def test_canonical_values(car):
    assert car.body.mass == 600.0 and car.body.roll_inertia == 250.0
    assert car.body.half_spacing == 0.75 and car.body.track_width == 1.5
    assert car.left == car.right
    assert car.left.tyre_stiffness == 150e3 and car.left.spring_stiffness == 16e3
    h = car.hydraulics
    assert h.cylinder_left.area_lower == pytest.approx(math.pi * 0.05 ** 2 / 4)
    assert h.cylinder_left.area_upper == pytest.approx(math.pi * (0.05 ** 2 - 0.025 ** 2) / 4)
    ports = [tuple(str(p) for p in c.ports) for c in h.circuits]
    assert ports == [("left.lower", "right.upper"), ("right.lower", "left.upper")]
    acc = h.circuits[0].elements[2].accumulator
    assert acc.capacitance == pytest.approx(0.8e-3 / (1.4 * 1.5e6))


def test_toml_round_trip(car, tmp_path):
    path = hisride.save_vehicle(car, tmp_path / "car.toml")
    assert hisride.load_vehicle(path) == car
    assert vehicle_to_toml(hisride.load_vehicle(path)) == path.read_text()
    conv = car.conventional(30e3, 2000.0, name="conv")
    assert hisride.load_vehicle(hisride.save_vehicle(conv, tmp_path / "c.toml")) == conv


def test_shipped_preset_is_the_canonical_car():
    from importlib import resources
    text = resources.files("hisride").joinpath("presets/typical.toml").read_text()
    assert vehicle_from_dict(tomllib.loads(text)) == hisride.typical()


@pytest.mark.parametrize("build,field", [
    (lambda: Body(0.0, 250, 0.75, 1.5), "Body.mass"),
    (lambda: Body(-600, 250, 0.75, 1.5), "Body.mass"),
    (lambda: Body(600, float("nan"), 0.75, 1.5), "Body.roll_inertia"),
    (lambda: Body(600, 250, float("inf"), 1.5), "Body.half_spacing"),
    (lambda: Body(600, 250, 0.75, "1.5"), "Body.track_width"),
    (lambda: Body(True, 250, 0.75, 1.5), "Body.mass"),
    (lambda: Corner(45, 150e3, -1, 16e3), "Corner.tyre_damping"),
    (lambda: Corner(0, 150e3, 100, 16e3), "Corner.unsprung_mass"),
    (lambda: Fluid(870, 0, 1.5e9), "Fluid.viscosity"),
    (lambda: Cylinder(0.05, 0.05, 2e-4, 1.5e-4), "Cylinder.rod"),
    (lambda: Cylinder(0.05, 0.06, 2e-4, 1.5e-4), "Cylinder.rod"),
    (lambda: Valve(-1e8), "Valve.resistance"),
    (lambda: Pipe(1.0, 0.025, "turbulent"), "Pipe.friction"),
    (lambda: Pipe(0.0, 0.025), "Pipe.length"),
    (lambda: Accumulator(8e-4, 1.5e6, 0.5), "Accumulator.polytropic_index"),
    (lambda: Branch(Valve(1e8)), "Branch.accumulator"),
    (lambda: Port("middle", "lower"), "Port.side"),
    (lambda: Circuit("A", ("left.lower", "right.upper"), ()), "Circuit.elements"),
    (lambda: Circuit("A", ("left.lower", "left.lower"), (Valve(1e8),)), "Circuit.ports"),
    (lambda: Circuit("A", ("left.lower", "right.upper"), (1.0,)), "Circuit.elements[0]"),
    (lambda: Circuit("A\nB", ("left.lower", "right.upper"), (Valve(1e8),)), "Circuit.name"),
])
def test_bad_parameters_raise_parameter_error(build, field):
    with pytest.raises(hisride.ParameterError) as info:
        build()
    assert isinstance(info.value, ValueError)
    assert info.value.field == field
    assert field in str(info.value)


def test_chamber_in_two_circuits_is_rejected(car):
    h = car.hydraulics
    dup = dataclasses.replace(h.circuits[1], ports=h.circuits[0].ports[::-1])
    with pytest.raises(hisride.ParameterError, match="already used"):
        dataclasses.replace(h, circuits=(h.circuits[0], dup))


def _data(car):
    return tomllib.loads(vehicle_to_toml(car))


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["body"].update(colour="red"), "body.colour"),
    (lambda d: d["body"].pop("mass"), "body.mass"),
    (lambda d: d["body"].update(mass="heavy"), "body.mass"),
    (lambda d: d["body"].update(mass=-1.0), "body.mass"),
    (lambda d: d.pop("left"), "left"),
    (lambda d: d.update(extra=1), "extra"),
    (lambda d: d["hydraulics"]["circuits"][0].update(elements=[]), "hydraulics.circuits[0].elements"),
    (lambda d: d["hydraulics"]["circuits"][0]["elements"][1].update(diameter=0.0),
     "hydraulics.circuits[0].elements[1].diameter"),
    (lambda d: d["hydraulics"]["circuits"][0]["elements"][0].update(type="spring"),
     "hydraulics.circuits[0].elements[0].type"),
    (lambda d: d["hydraulics"]["circuits"][1]["elements"][2]["accumulator"].pop("pressure"),
     "hydraulics.circuits[1].elements[2].accumulator.pressure"),
    (lambda d: d["hydraulics"]["cylinders"]["left"].update(rod=0.07),
     "hydraulics.cylinders.left.rod"),
    (lambda d: d["hydraulics"]["circuits"][0].update(ports=["left.lower"]),
     "hydraulics.circuits[0].ports"),
    (lambda d: d["hydraulics"].update(circuits=[]), "hydraulics.circuits"),
])
def test_bad_toml_fields_are_named(car, mutate, field):
    data = _data(car)
    mutate(data)
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == field, str(info.value)


def test_bad_files(tmp_path):
    with pytest.raises(hisride.ParameterError, match="cannot be read"):
        hisride.load_vehicle(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[body\nmass = ")
    with pytest.raises(hisride.ParameterError, match="not valid TOML"):
        hisride.load_vehicle(bad)


def test_symmetry_detection(car):
    assert car.is_symmetric and car.mirrored().is_symmetric
    heavy = dataclasses.replace(car, left=dataclasses.replace(car.left, unsprung_mass=50.0))
    assert not heavy.is_symmetric
    assert heavy.mirrored().right.unsprung_mass == 50.0


def test_toml_without_comments_and_odd_names(car, tmp_path):
    odd = car.conventional(2e4, 1e3, name='a  # "quoted" name')
    text = vehicle_to_toml(odd, comments=False)
    assert "# kg" not in text
    assert hisride.load_vehicle(hisride.save_vehicle(odd, tmp_path / "o.toml", comments=False)) == odd
