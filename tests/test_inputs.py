"""Bad input from users: vehicle files and paths, and a property-based sweep
over mutated vehicle descriptions (issue 8, item 4).

Every bad input must be a :class:`hisride.ParameterError` naming what is
wrong; nothing may hang, exhaust memory or escape as another exception.
"""
import copy
import dataclasses
import math
import os
import re
import sys
import threading
from importlib import resources

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hisride
from hisride.io import MAX_DEPTH, MAX_FILE_BYTES, vehicle_from_dict, vehicle_from_toml, vehicle_to_toml
from hisride.params import FIELD_BOUNDS, MAX_NAME_LENGTH

import variants

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

PRESET = resources.files("hisride").joinpath("presets/typical.toml").read_text("utf-8")


def _in_thread(func, timeout=10.0):
    """Run ``func()`` in a thread; (finished, exception raised or None)."""
    out = {}

    def run():
        try:
            func()
        except BaseException as err:    # noqa: BLE001 - reported to the test
            out["err"] = err

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    return not t.is_alive(), out.get("err")


def _release(fifo):
    """Open the other end of ``fifo`` so that a thread blocked on it returns."""
    for flags in (os.O_WRONLY | os.O_NONBLOCK, os.O_RDONLY | os.O_NONBLOCK):
        try:
            os.close(os.open(fifo, flags))
        except OSError:
            pass


# --- reading -----------------------------------------------------------------

@pytest.mark.parametrize("path", ["", None, 3, b"car.toml", "a\0b.toml"])
def test_load_vehicle_needs_a_path(path):
    with pytest.raises(hisride.ParameterError) as info:
        hisride.load_vehicle(path)
    assert info.value.field == "vehicle file" and info.value.value == path
    assert info.value.allowed == "must be a path to a TOML file"


def test_load_vehicle_refuses_a_directory(tmp_path):
    with pytest.raises(hisride.ParameterError, match="regular file, not a directory"):
        hisride.load_vehicle(tmp_path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_load_vehicle_does_not_wait_on_a_fifo(tmp_path):
    fifo = tmp_path / "car.toml"
    os.mkfifo(fifo)
    finished, err = _in_thread(lambda: hisride.load_vehicle(fifo))
    if not finished:
        _release(fifo)
    assert finished, "load_vehicle blocked on a FIFO"
    assert isinstance(err, hisride.ParameterError) and "FIFO" in str(err)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_load_vehicle_refuses_a_device():
    with pytest.raises(hisride.ParameterError, match="character device"):
        hisride.load_vehicle("/dev/zero")


def test_load_vehicle_size_limit(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_FILE_BYTES + 1))
    with pytest.raises(hisride.ParameterError, match="at most 4194304 bytes"):
        hisride.load_vehicle(big)
    padded = tmp_path / "padded.toml"          # a real car, exactly at the limit
    body = PRESET.encode()
    padded.write_bytes(body + b"#" * (MAX_FILE_BYTES - len(body) - 1) + b"\n")
    assert padded.stat().st_size == MAX_FILE_BYTES
    assert hisride.load_vehicle(padded) == hisride.typical()


def test_load_vehicle_needs_utf8_and_accepts_a_byte_order_mark(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(PRESET.replace('"typical"', '"Günther"').encode("latin-1"))
    with pytest.raises(hisride.ParameterError, match="not UTF-8"):
        hisride.load_vehicle(bad)
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + PRESET.encode())
    assert hisride.load_vehicle(bom) == hisride.typical()


@pytest.mark.parametrize("text", [
    "a = " + "[" * 100_000 + "]" * 100_000,
    "a = " + "{b = " * 100_000 + "1" + "}" * 100_000,
    "a" + ".a" * 3000 + " = 1",
    "[" + "a." * 3000 + "a]\nx = 1",
    PRESET + "[body.x" + ".y" * (MAX_DEPTH - 1) + "]\n",
])
def test_deep_nesting_is_refused_before_parsing(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(hisride.ParameterError, match="nested too deeply"):
        hisride.load_vehicle(path)


def test_brackets_and_dots_in_strings_and_comments_are_not_structure():
    deep = "[" * 50 + "." * 50 + "{" * 50
    text = PRESET.replace('name = "typical"', f'name = "{deep[:MAX_NAME_LENGTH]}"  # {deep}')
    assert vehicle_from_toml(text).name == deep[:MAX_NAME_LENGTH]
    for value in (f'"""{deep}\n{deep}"""', f"'''{deep}\n'''", f"'{deep}'", f'"\\"{deep}"',
                  '"""a""""', "'''a''''"):
        with pytest.raises(hisride.ParameterError) as info:
            vehicle_from_toml(PRESET.replace("[left]\n", f"[left]\nnote = {value}\n"))
        assert info.value.field == "left.note", value


def test_nesting_just_within_the_limit_reaches_the_field_check():
    # MAX_DEPTH levels counting the file itself: body.x.y... is then an unknown key
    text = PRESET + "[body.x" + ".y" * (MAX_DEPTH - 3) + "]\n"
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_toml(text)
    assert info.value.field == "body.x"


def test_deep_python_structures_are_refused_without_recursion(car):
    data = tomllib.loads(vehicle_to_toml(car))
    deep = leaf = {}
    for _ in range(100_000):
        leaf["x"] = {}
        leaf = leaf["x"]
    data["body"]["colour"] = deep
    with pytest.raises(hisride.ParameterError, match="nested too deeply"):
        vehicle_from_dict(data)
    loop = tomllib.loads(vehicle_to_toml(car))
    loop["left"]["self"] = loop
    with pytest.raises(hisride.ParameterError, match="nested too deeply"):
        vehicle_from_dict(loop)


def test_integers_too_long_for_python_are_parameter_errors():
    with pytest.raises(hisride.ParameterError, match="integer too long"):
        vehicle_from_toml(PRESET.replace("mass = 600.0", "mass = " + "9" * 5000))


def test_too_many_elements(car):
    data = tomllib.loads(vehicle_to_toml(car))
    data["hydraulics"]["circuits"][0]["elements"] *= 30
    with pytest.raises(hisride.ParameterError) as info:
        vehicle_from_dict(data)
    assert info.value.field == "hydraulics.circuits[0].elements"


# --- writing -----------------------------------------------------------------

@pytest.mark.parametrize("path", ["", None, 3, "a\0b.toml"])
def test_save_vehicle_needs_a_path(car, path):
    with pytest.raises(hisride.ParameterError) as info:
        hisride.save_vehicle(car, path)
    assert info.value.field == "output file" and info.value.value == path


def test_save_vehicle_never_replaces_a_directory(car, tmp_path):
    (tmp_path / "keep").write_text("x")
    with pytest.raises(hisride.ParameterError, match="not a directory; it is not overwritten"):
        hisride.save_vehicle(car, tmp_path)
    assert (tmp_path / "keep").read_text() == "x"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_save_vehicle_does_not_wait_on_a_fifo(car, tmp_path):
    fifo = tmp_path / "car.toml"
    os.mkfifo(fifo)
    finished, err = _in_thread(lambda: hisride.save_vehicle(car, fifo))
    if not finished:
        _release(fifo)
    assert finished, "save_vehicle blocked on a FIFO"
    assert isinstance(err, hisride.ParameterError) and "FIFO" in str(err)


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null")
def test_save_vehicle_does_not_write_to_a_device(car):
    with pytest.raises(hisride.ParameterError, match="character device"):
        hisride.save_vehicle(car, "/dev/null")


def test_save_vehicle_overwrites_a_regular_file_exactly(car, tmp_path):
    path = tmp_path / "car.toml"
    path.write_text("#" * 100_000)
    assert hisride.save_vehicle(car, str(path)) == path
    assert path.read_text(encoding="utf-8") == vehicle_to_toml(car)


def test_save_vehicle_needs_a_vehicle(tmp_path):
    path = tmp_path / "car.toml"
    with pytest.raises(hisride.ParameterError) as info:
        hisride.save_vehicle("typical", path)
    assert info.value.field == "vehicle" and not path.exists()


def test_save_vehicle_reports_an_unwritable_place(car, tmp_path):
    with pytest.raises(hisride.ParameterError, match="cannot be written"):
        hisride.save_vehicle(car, tmp_path / "no" / "such" / "dir.toml")


# --- first-wave cars keep loading --------------------------------------------

def test_the_shipped_preset_and_the_test_variants_round_trip(car, tmp_path):
    path = resources.files("hisride").joinpath("presets/typical.toml")
    assert hisride.load_vehicle(str(path)) == car
    for make in (variants.long_thin, variants.asymmetric, variants.two_accumulators,
                 lambda c: variants.redesigned(c, 4e-4, 1.5e6, 1.2e10)):
        v = make(car)
        assert hisride.load_vehicle(hisride.save_vehicle(v, tmp_path / "v.toml")) == v


# --- property-based: mutated descriptions ------------------------------------

def _floats(obj):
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


def _assert_plausible(v):
    """Every float finite and within FIELD_BOUNDS, the rules hold, and the car
    survives a TOML round trip."""
    assert isinstance(v, hisride.Vehicle)
    floats = list(_floats(v))
    assert floats
    for name, x in floats:
        lo, hi = FIELD_BOUNDS[name]
        assert math.isfinite(x) and lo <= x <= hi, (name, x)
    names = [v.name] + ([c.name for c in v.hydraulics.circuits] if v.hydraulics else [])
    assert all(isinstance(n, str) and 0 < len(n) <= MAX_NAME_LENGTH and n.isprintable()
               for n in names)
    if v.hydraulics:
        assert all(c.rod < c.bore for c in (v.hydraulics.cylinder_left, v.hydraulics.cylinder_right))
        assert len({hisride.params.safe_name(n) for n in names[1:]}) == len(names) - 1
    assert vehicle_from_toml(vehicle_to_toml(v)) == v


def _paths(node, path=()):
    """Every path into the parsed canonical file (tables, arrays and leaves)."""
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))


CANONICAL = tomllib.loads(PRESET)
PATHS = [p for p in _paths(CANONICAL) if p]

NASTY = [10 ** 400, -(10 ** 400), 2 ** 63, 10 ** 20, 1e300, -1e300, 1e-300, 5e-324, -1, -1.0,
         0, 0.0, -0.0, float("nan"), float("inf"), -float("inf"), "nan", "inf", "1e8", "",
         "A", "x" * 200, "left.lower", "valve", "branch", "pipe", "dissipative", True, False,
         None, {}, {"a": {"b": 1}}, [], [1.0], [[[]]], ["left.lower", "left.lower"],
         {"type": "valve", "resistance": 1e8}, {"type": "branch"}]
VALUES = st.one_of(st.sampled_from(NASTY), st.floats(), st.integers(),
                   st.text(max_size=80), st.lists(st.sampled_from(NASTY), max_size=3))


def _navigate(data, path):
    for p in path:
        data = data[p]
    return data


@st.composite
def mutated_dicts(draw):
    data = copy.deepcopy(CANONICAL)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["set", "set", "set", "delete", "add", "duplicate"]))
        path = draw(st.sampled_from(PATHS))
        try:
            parent = _navigate(data, path[:-1])
            if kind == "set":
                parent[path[-1]] = draw(VALUES)
            elif kind == "delete":
                del parent[path[-1]]
            elif kind == "add" and isinstance(parent, dict):
                parent[draw(st.text(max_size=12))] = draw(VALUES)
            elif kind == "duplicate":
                circuits = data["hydraulics"]["circuits"]
                twin = copy.deepcopy(circuits[draw(st.integers(0, len(circuits) - 1))])
                if draw(st.booleans()):
                    twin["name"] = draw(st.sampled_from(["C", "A", "A.", "A_"]))
                circuits.append(twin)
        except (KeyError, IndexError, TypeError):
            pass    # an earlier mutation removed or replaced the path
    return data


@settings(derandomize=True, max_examples=400, deadline=None, database=None)
@given(mutated_dicts())
def test_mutated_dicts_give_a_plausible_car_or_a_parameter_error(data):
    try:
        v = vehicle_from_dict(data)
    except hisride.ParameterError as err:
        assert err.field and isinstance(err.allowed, str) and err.allowed
        return
    _assert_plausible(v)


_NUMBERS = [m for m in re.finditer(r"(?<== )[-+0-9.e]+(?=[ ,}\n])", PRESET)]
LITERALS = ["9" * 401, "-" + "9" * 401, "1e300", "-1e300", "1e-300", "nan", "-inf", "+inf",
            "-1", "0", "0.0", '"nan"', '"x"', "{}", "[]", "[[[]]]", "{a = {b = 1}}", "true",
            "1979-05-27", "07:32:00", "0x1F", "0o17", "0b101", "1_000.5", "+1.5", "9" * 5000,
            "[" * (MAX_DEPTH + 5) + "]" * (MAX_DEPTH + 5), "'''a'''", '"""b"""']


@st.composite
def mutated_texts(draw):
    text = PRESET
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["number", "number", "number", "line", "dup", "cut", "insert"]))
        if kind == "number":
            m = draw(st.sampled_from(_NUMBERS))
            lit = draw(st.one_of(st.sampled_from(LITERALS), st.floats().map(repr),
                                 st.integers().map(str)))
            text = text[:m.start()] + lit + text[m.end():] if text[m.start():m.end()] == m.group() \
                else text
        elif kind == "line":
            lines = text.split("\n")
            del lines[draw(st.integers(0, len(lines) - 1))]
            text = "\n".join(lines)
        elif kind == "dup":
            at = text.rfind("[[hydraulics.circuits]]")
            if at >= 0:
                text = text + "\n" + text[at:]
        elif kind == "cut":
            text = text[:draw(st.integers(0, len(text)))]
        else:
            at = draw(st.integers(0, len(text)))
            text = text[:at] + draw(st.text(max_size=20)) + text[at:]
    raw = text.encode("utf-8")
    if draw(st.booleans()) and draw(st.booleans()):
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.binary(min_size=1, max_size=8)) + raw[at:]
    return raw


@settings(derandomize=True, max_examples=400, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=mutated_texts())
def test_mutated_files_give_a_plausible_car_or_a_parameter_error(tmp_path, raw):
    path = tmp_path / "car.toml"
    path.write_bytes(raw)
    try:
        v = hisride.load_vehicle(path)
    except hisride.ParameterError as err:
        assert err.field and err.allowed
        return
    _assert_plausible(v)
