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


# --- Plausibility bounds, names, types (issue 8, item 4) ---------------------

import re  # noqa: E402

import numpy as np  # noqa: E402

from hisride.params import (FIELD_BOUNDS, FIELD_UNITS, MAX_NAME_LENGTH, Hydraulics,  # noqa: E402
                            Vehicle, safe_name)


def _leaves(node, path=()):
    """(path, value) of every numeric leaf of a parsed vehicle file."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, node


def _dotted(path):
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _set(data, path, value):
    for p in path[:-1]:
        data = data[p]
    data[path[-1]] = value


CANONICAL_LEAVES = list(_leaves(tomllib.loads(vehicle_to_toml(hisride.typical()))))


def _floats(obj):
    """(field name, value) of every float in a dataclass tree."""
    if isinstance(obj, tuple):
        for o in obj:
            yield from _floats(o)
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            if isinstance(val, float):
                yield f.name, val
            else:
                yield from _floats(val)


def _scaled(obj, factor):
    """``obj`` with every float multiplied by ``factor(name, value)``."""
    if isinstance(obj, tuple):
        return tuple(_scaled(o, factor) for o in obj)
    if not dataclasses.is_dataclass(obj):
        return obj
    changes = {}
    for f in dataclasses.fields(obj):
        val = getattr(obj, f.name)
        changes[f.name] = val * factor(f.name, val) if isinstance(val, float) else _scaled(val, factor)
    return dataclasses.replace(obj, **changes)


def test_bounds_cover_every_numeric_field_and_the_docstring_table_matches():
    assert set(FIELD_BOUNDS) == set(FIELD_UNITS)
    from hisride.car.io import preset
    full = preset("full_car_roll_his")
    full_floats = list(_floats(full.body)) + [x for c in full.corners for x in _floats(c)]
    # the nonlinear elements' fields (issue 15) from the nonlinear example car
    from hisride.nonlinear import example_car
    full_floats += list(_floats(example_car()))
    full_floats += list(_floats(hisride.params.OrificeValve(
        laminar_resistance=1e8, coefficient=1e12, linearisation_flow=1e-4)))
    assert {name for name, _ in _floats(hisride.typical())} | \
        {name for name, _ in full_floats if name in FIELD_BOUNDS} == set(FIELD_BOUNDS)
    table = {}
    for line in hisride.params.__doc__.splitlines():
        cells = line.split()
        if len(cells) >= 5 and cells[0] in FIELD_BOUNDS:
            table[cells[0]] = (cells[1:-3], float(cells[-3]), float(cells[-2])) \
                if cells[0] != "resistance" else (cells[1:-4], float(cells[-4]), float(cells[-3]))
    assert set(table) == set(FIELD_BOUNDS)
    for name, (unit, lo, hi) in table.items():
        assert " ".join(unit) == FIELD_UNITS[name] and (lo, hi) == FIELD_BOUNDS[name], name
        assert all(lo <= v <= hi for n, v in _floats(hisride.typical()) if n == name), name
        assert all(lo <= v <= hi for n, v in full_floats if n == name), name


@pytest.mark.parametrize("factor", [0.01, 0.1, 10.0, 100.0])
def test_canonical_car_scaled_in_one_go_is_valid(factor):
    car = _scaled(hisride.typical(), lambda n, v: 1.0 if n == "polytropic_index" else factor)
    assert car.body.mass == pytest.approx(600.0 * factor)
    assert vehicle_from_dict(_data(car)) == car


@pytest.mark.parametrize("name", sorted(set(FIELD_BOUNDS) - {"polytropic_index"}))
@pytest.mark.parametrize("factor", [0.01, 100.0])
def test_canonical_car_with_one_field_scaled_0_01_to_100_is_valid(name, factor):
    def f(n, v):
        # rod < bore is a rule: a 100 x rod comes with a 100 x bore, a 0.01 x bore with a 0.01 x rod
        partner = (name == "rod" and n == "bore" and factor > 1) or \
            (name == "bore" and n == "rod" and factor < 1)
        return factor if n == name or partner else 1.0
    car = _scaled(hisride.typical(), f)
    assert vehicle_from_dict(_data(car)) == car
    assert [v for n, v in _floats(car) if n == name] == \
        [pytest.approx(v * factor) for n, v in _floats(hisride.typical()) if n == name]


def test_random_cars_scaled_0_01_to_100_field_by_field_are_valid():
    rng = np.random.default_rng(8)
    for _ in range(200):
        def f(n, v):
            if n == "polytropic_index":
                return float(rng.uniform(1.0, 2.0)) / v
            return float(np.exp(rng.uniform(np.log(0.01), np.log(100.0))))
        car = hisride.typical()
        h = car.hydraulics
        # draw the cylinders with rod < bore, the rest field by field
        cyl = []
        for c in (h.cylinder_left, h.cylinder_right):
            bore, rod = c.bore * f("bore", c.bore), c.rod * f("rod", c.rod)
            rod = rod if rod < bore else bore * float(rng.uniform(0.2, 0.8))
            cyl.append(Cylinder(bore, rod, c.volume_lower * f("volume_lower", 0.0),
                                c.volume_upper * f("volume_upper", 0.0)))
        car = dataclasses.replace(
            car, body=_scaled(car.body, f), left=_scaled(car.left, f), right=_scaled(car.right, f),
            hydraulics=dataclasses.replace(h, fluid=_scaled(h.fluid, f), cylinder_left=cyl[0],
                                           cylinder_right=cyl[1],
                                           circuits=_scaled(h.circuits, f)))
        assert vehicle_from_dict(_data(car)) == car


def _outside(name):
    lo, hi = FIELD_BOUNDS[name]
    if lo < 0:                                   # a signed field (roll_centre_height)
        return [hi * 2, 1e300, lo * 2, -1e300]
    return [hi * 2, 1e300] + ([-1.0] if lo == 0 else [lo / 2, 1e-300, 0.0, -1.0])


@pytest.mark.parametrize("path,value",
                         [(p, x) for p, v in CANONICAL_LEAVES for x in _outside(p[-1])])
def test_every_field_outside_its_bounds_is_named_with_the_range_and_unit(path, value):
    data = _data(hisride.typical())
    if path[-1] == "bore" and value < 0.025:          # keep rod < bore out of the way
        _set(data, path[:-1] + ("rod",), value / 2 if value > 0 else 0.0125)
    _set(data, path, value)
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    err = info.value
    assert err.field == _dotted(path) and err.value == value, str(err)
    lo, hi = FIELD_BOUNDS[path[-1]]
    unit = FIELD_UNITS[path[-1]]
    assert f"[{lo:g}, {hi:g}]" in err.allowed
    assert (unit in err.allowed) if unit != "-" else "dimensionless" in err.allowed


@pytest.mark.parametrize("path,value", [
    (("body", "mass"), 1e-6),
    (("body", "half_spacing"), 1e300),
    (("body", "track_width"), 1e300),
    (("left", "tyre_damping"), 1e300),
    (("hydraulics", "circuits", 0, "elements", 1, "length"), 1e300),
    (("hydraulics", "cylinders", "left", "volume_lower"), 1e300),
    (("hydraulics", "cylinders", "right", "bore"), 1e300),
    (("hydraulics", "circuits", 1, "elements", 3, "diameter"), 1e300),
    (("hydraulics", "circuits", 1, "elements", 3, "diameter"), 1e-300),
    (("hydraulics", "fluid", "density"), 1e300),
])
def test_the_absurd_values_found_in_issue_8(path, value):
    data = _data(hisride.typical())
    _set(data, path, value)
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == _dotted(path)


@pytest.mark.parametrize("path", [p for p, _ in CANONICAL_LEAVES])
def test_a_401_digit_integer_anywhere_is_a_parameter_error(path):
    text = vehicle_to_toml(hisride.typical())
    huge = "9" * 401
    data = _data(hisride.typical())
    _set(data, path, int(huge))
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == _dotted(path)
    # the same through the TOML text of the canonical preset (first leaf, body.mass)
    if path == ("body", "mass"):
        with pytest.raises(hisride.ParameterError) as info:
            vehicle_from_dict(tomllib.loads(text.replace("mass = 600.0", f"mass = {huge}")))
        assert info.value.field == "body.mass"


def test_numbers_python_cannot_even_print_are_parameter_errors():
    with pytest.raises(hisride.ParameterError) as info:
        Body(10 ** 5000, 250, 0.75, 1.5)
    assert info.value.field == "Body.mass" and "too long" in str(info.value)


@pytest.mark.parametrize("build,field", [
    (lambda c: Valve("1.5e8"), "Valve.resistance"),
    (lambda c: Pipe("1.0", 0.025), "Pipe.length"),
    (lambda c: Pipe(1.0, 0.025, friction=3), "Pipe.friction"),
    (lambda c: Accumulator(8e-4, "1.5e6"), "Accumulator.pressure"),
    (lambda c: Fluid(870, 3e-5, "nan"), "Fluid.bulk_modulus"),
    (lambda c: Cylinder(0.05, None, 2e-4, 1.5e-4), "Cylinder.rod"),
    (lambda c: Corner(45, 150e3, 100, 16e3, damper=[0.0]), "Corner.damper"),
    (lambda c: Body(600, 250, 0.75, 1.5 + 0j), "Body.track_width"),
    (lambda c: Body(np.bool_(True), 250, 0.75, 1.5), "Body.mass"),
    (lambda c: Port(1, "lower"), "Port.side"),
    (lambda c: Vehicle("x", c.left, c.left, c.right), "Vehicle.body"),
    (lambda c: Vehicle("x", c.body, "left", c.right), "Vehicle.left"),
    (lambda c: Vehicle("x", c.body, c.left, None), "Vehicle.right"),
    (lambda c: Vehicle("x", c.body, c.left, c.right, "his"), "Vehicle.hydraulics"),
    (lambda c: Vehicle(None, c.body, c.left, c.right), "Vehicle.name"),
    (lambda c: dataclasses.replace(c.hydraulics, circuits=None), "Hydraulics.circuits"),
    (lambda c: dataclasses.replace(c.hydraulics, circuits=c.hydraulics.circuits[0]),
     "Hydraulics.circuits"),
    (lambda c: dataclasses.replace(c.hydraulics, circuits=(c.hydraulics.circuits[0], "B")),
     "Hydraulics.circuits[1]"),
    (lambda c: dataclasses.replace(c.hydraulics, fluid=c.body), "Hydraulics.fluid"),
    (lambda c: Circuit("A", None, (Valve(1e8),)), "Circuit.ports"),
    (lambda c: Circuit("A", "left.lower", (Valve(1e8),)), "Circuit.ports"),
    (lambda c: Circuit("A", ("left.lower", "middle.upper"), (Valve(1e8),)), "Circuit.ports[1]"),
    (lambda c: Circuit("A", ("left.lower", 7), (Valve(1e8),)), "Circuit.ports[1]"),
    (lambda c: Circuit("A", ("left.lower", "right.upper"), 5), "Circuit.elements"),
    (lambda c: Circuit("A", ("left.lower", "right.upper"), (Valve(1e8),) * 101), "Circuit.elements"),
    (lambda c: Circuit(3, ("left.lower", "right.upper"), (Valve(1e8),)), "Circuit.name"),
    (lambda c: Branch(Accumulator(8e-4, 1.5e6), None), "Branch.elements"),
    (lambda c: Branch(Accumulator(8e-4, 1.5e6), (c.hydraulics.circuits[0].elements[2],)),
     "Branch.elements[0]"),
])
def test_wrong_types_are_parameter_errors(car, build, field):
    with pytest.raises(hisride.ParameterError) as info:
        build(car)
    assert info.value.field == field, str(info.value)


def test_numpy_scalars_are_numbers():
    body = Body(np.float64(600), np.int64(250), np.float32(0.75), 1.5)
    assert body == Body(600.0, 250.0, 0.75, 1.5)
    assert all(type(getattr(body, f.name)) is float for f in dataclasses.fields(body)
               if getattr(body, f.name) is not None)


def test_circuit_names_are_unique(car):
    h = car.hydraulics
    twin = dataclasses.replace(h.circuits[1], name="A")
    with pytest.raises(hisride.ParameterError) as info:
        dataclasses.replace(h, circuits=(h.circuits[0], twin))
    assert info.value.field == "Hydraulics.circuits[1].name" and "unique" in str(info.value)
    data = _data(car)
    data["hydraulics"]["circuits"][1]["name"] = "A"
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == "hydraulics.circuits[1].name"
    # names that differ but give the models the same identifier clash too
    a, b = (dataclasses.replace(c, name=n) for c, n in zip(h.circuits, ("A.1", "A 1")))
    with pytest.raises(hisride.ParameterError, match="same identifier 'A_1'"):
        Hydraulics(h.fluid, h.cylinder_left, h.cylinder_right, (a, b))
    # duplicating a whole circuit (same name, same chambers) is caught as well
    data = _data(car)
    data["hydraulics"]["circuits"].append(data["hydraulics"]["circuits"][0])
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == "hydraulics.circuits[2].name"


@pytest.mark.parametrize("name", ["x" * (MAX_NAME_LENGTH + 1), "", "tab\there", "new\nline", "\x00"])
def test_names_are_printable_and_bounded(car, name):
    with pytest.raises(hisride.ParameterError) as info:
        dataclasses.replace(car, name=name)
    assert info.value.field == "Vehicle.name"
    with pytest.raises(hisride.ParameterError) as info:
        dataclasses.replace(car.hydraulics.circuits[0], name=name)
    assert info.value.field == "Circuit.name"
    data = _data(car)
    data["name"] = name
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == "name" and str(MAX_NAME_LENGTH) in info.value.allowed


def test_derived_names_stay_within_the_limit(car):
    long = dataclasses.replace(car, name="n" * MAX_NAME_LENGTH)
    assert long.mirrored().name == "n" * (MAX_NAME_LENGTH - 9) + "-mirrored"
    assert long.conventional(2e4, 1e3).name.endswith("-conventional")
    assert len(long.conventional(2e4, 1e3).name) == MAX_NAME_LENGTH
    assert car.mirrored().name == "typical-mirrored"


@pytest.mark.parametrize("text,expected", [
    ("car v1.2", "car_v1_2"), ("typical", "typical"), ("long-thin", "long-thin"),
    ("-x", "_-x"), ("", "_"), ("sys[0]", "sys_0_"), ("Günther", "G_nther"),
    ('a  # "quoted" name', "a_____quoted__name"),
])
def test_safe_name(text, expected):
    assert safe_name(text) == expected


def test_safe_names_work_as_python_control_system_and_signal_names():
    import control
    for text in ["car v1.2", "-neg", "a.b.c", "x[1:2]", "sp ace", "-", ".", "日本"]:
        name = safe_name(text)
        assert re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_-]*", name)
        a = control.ss(-1.0, 1.0, 1.0, 0.0, inputs=[f"{name}_u"], outputs=[f"{name}_y"], name=name)
        b = control.ss(-2.0, 1.0, 1.0, 0.0, inputs=["v"], outputs=["w"], name=f"{name}_b")
        sys = control.interconnect([a, b], connections=[[f"{name}_b.v", f"{name}.{name}_y"]],
                                   inplist=[f"{name}.{name}_u"], outlist=[f"{name}_b.w"],
                                   name=f"{name}_all")
        assert sys.nstates == 2
    with pytest.raises(hisride.ParameterError):
        safe_name(None)


# --- Nonlinear elements (issue 15, item 1) -----------------------------------

from hisride.params import OrificeValve  # noqa: E402


def test_nonlinear_car_round_trips_and_linearises_to_the_canonical_car(car, tmp_path):
    from hisride.nonlinear import example_car
    nl = example_car()
    path = hisride.save_vehicle(nl, tmp_path / "nl.toml")
    text = path.read_text()
    assert 'kind = "orifice"' in text and "stroke_dependent = true" in text
    assert "precharge_pressure" in text and "gas_volume" not in text
    back = hisride.load_vehicle(path)
    assert back == nl and vehicle_to_toml(back) == text
    acc = nl.hydraulics.circuits[0].elements[2].accumulator
    ref = car.hydraulics.circuits[0].elements[2].accumulator
    assert acc.capacitance == pytest.approx(ref.capacitance, rel=1e-14)
    assert nl.hydraulics.circuits[0].elements[0].resistance == 1.5e8
    k = nl.hydraulics.circuits[0].elements[2].elements[0]
    assert k.orifice_coefficient(870.0) == pytest.approx(1e12, rel=1e-12)
    # the linear valve is written exactly as before
    assert vehicle_to_toml(car) == vehicle_to_toml(hisride.load_vehicle(
        hisride.save_vehicle(car, tmp_path / "c.toml")))
    assert '{type = "valve", resistance = 150000000.0}' in vehicle_to_toml(car)


@pytest.mark.parametrize("build,field", [
    (lambda: OrificeValve(laminar_resistance=1e8), "OrificeValve.discharge_coefficient"),
    (lambda: OrificeValve(laminar_resistance=1e8, discharge_coefficient=0.7),
     "OrificeValve.area"),
    (lambda: OrificeValve(laminar_resistance=1e8, coefficient=1e12, area=1e-5),
     "OrificeValve.coefficient"),
    (lambda: OrificeValve(laminar_resistance=0.0, coefficient=1e12),
     "OrificeValve.laminar_resistance"),
    (lambda: OrificeValve(laminar_resistance=1e8, discharge_coefficient=1.5, area=1e-5),
     "OrificeValve.discharge_coefficient"),
    (lambda: Accumulator(None, 1.5e6), "Accumulator.gas_volume"),
    (lambda: Accumulator(8e-4, 1.5e6, 1.4, 9e5, 1e-3), "Accumulator.gas_volume"),
    (lambda: Accumulator(None, 1.5e6, 1.4, 9e5), "Accumulator.precharge_volume"),
    (lambda: Accumulator(None, 1.5e6, 1.4, 2e6, 1e-3), "Accumulator.precharge_pressure"),
    (lambda: Cylinder(0.05, 0.025, 2e-4, 1.5e-4, 1), "Cylinder.stroke_dependent"),
])
def test_bad_nonlinear_elements_raise_parameter_error(build, field):
    with pytest.raises(hisride.ParameterError) as info:
        build()
    assert info.value.field == field


def _nl_data():
    from hisride.nonlinear import example_car
    return tomllib.loads(vehicle_to_toml(example_car()))


NL_LEAVES = [(p, v) for p, v in _leaves(_nl_data()) if p[-1] in
             ("laminar_resistance", "coefficient", "discharge_coefficient", "area",
              "precharge_pressure", "precharge_volume")]


@pytest.mark.parametrize("path,value", [(p, x) for p, v in NL_LEAVES[:6] for x in _outside(p[-1])])
def test_nonlinear_fields_outside_their_bounds_are_named(path, value):
    data = _nl_data()
    _set(data, path, value)
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == _dotted(path), str(info.value)


def test_unknown_valve_kind_is_named():
    data = _nl_data()
    data["hydraulics"]["circuits"][0]["elements"][0]["kind"] = "turbulent"
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == "hydraulics.circuits[0].elements[0].kind"
