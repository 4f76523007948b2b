"""Seeded fuzz of the command line, in process through ``hisride.cli.main``.

Two campaigns, each from a fixed seed (so a failure is reproducible: the
message prints the argv or the mutated file):

* random argument sets: commands, flags and values drawn from pools of
  ordinary, huge, tiny, negative, NaN/inf, empty and garbage values;
* mutated vehicle files: the canonical TOML with numbers scaled or replaced,
  lines dropped, duplicated or garbled, read by ``modes --vehicle FILE
  --json`` (and, when valid, ``frf``).

The contract checked on every run: exit status 2 with exactly one stderr
line and nothing on stdout, or success (status 0, or 1 for ``check``) with
every stderr line a one-line warning and every number printed finite (strict
JSON for ``--json``).  Never a traceback, never an internal error.

``report`` is kept out of the loop (seconds per run; its own tests cover it),
``check --branches 16`` too (1,122 states), and ``rms --method h2`` runs with
the default band and waviness only (other ones refit the road filters, for
seconds each).
"""
from __future__ import annotations

import json
import re
from importlib import resources

import numpy as np
import pytest

from hisride.cli import main

SEED = 20261213
N_ARGV = 160
N_TOML = 80

#: Ordinary values (drawn 60 % of the time) and hostile ones.
SPEEDS = ["10", "30", "12.5", "0.5", "2", "20", "10,30", "150", "0.1"]
FREQS = ["0.5,1,2", "0", "1", "0,20", "1e-6,1e6", "1.5", "3,1,2"]
BANDS = ["0,20", "0,5", "2,30", "0,1000", "0.001,1"]
BAD = ["0", "-1", "-0", "1e300", "-1e300", "1e-300", "5e-324", "1e5", "1e7", "nan", "NaN",
       "inf", "-inf", "", " ", "x", "1e", "0x10", "1_000", "\u0661\u0660", ".5", "3.", "--",
       "1,,2", ",", "\u00a0", "9" * 400, "\N{COLLISION SYMBOL}", "a,b", "1;2", "0,nan", "5,1",
       "20,0", "0,inf", "1e-300,1", "0,1001", "0,1e-4", "1,2,3"]
VEHICLES = ["", "/nonexistent/car.toml", ".", "/dev/null", "/", "PRESET", "PRESET",
            "car.toml\0x"]
TEXT = re.compile(r"(?<![A-Za-z_])(nan|inf|infinity)(?![A-Za-z_])", re.IGNORECASE)


def _preset():
    return str(resources.files("hisride").joinpath("presets/typical.toml"))


def _pick(rng, pool):
    return pool[int(rng.integers(len(pool)))]


def _maybe(rng, p=0.5) -> bool:
    return bool(rng.random() < p)


def _value(rng, good):
    return _pick(rng, good) if _maybe(rng, 0.6) else _pick(rng, BAD)


def _random_argv(rng) -> list[str]:
    """One argument set: a real command most of the time, with random flags."""
    cmd = _pick(rng, ["modes", "frf", "frf", "rms", "rms", "rms", "weighting", "check",
                      "check", "vehicle", "nosuch", "--version"])
    argv = [cmd]
    if cmd == "modes":
        if _maybe(rng):
            argv += ["--method", _pick(rng, ["exact", "ss", "ss", "x", ""])]
    elif cmd == "frf":
        if _maybe(rng, 0.9):
            argv += ["--freqs", _value(rng, FREQS)]
        if _maybe(rng, 0.4):
            argv += ["--method", _pick(rng, ["exact", "ss", "ss", "h2"])]
    elif cmd == "rms":
        for _ in range(int(rng.integers(0, 3))):
            argv += ["--speed", _value(rng, SPEEDS)]
        if _maybe(rng, 0.3):
            argv += ["--band", _value(rng, BANDS)]
        if _maybe(rng, 0.4):
            argv += ["--method", _pick(rng, ["quadrature", "h2", "h2", "x"])]
        if _maybe(rng, 0.3):
            argv += ["--road-c", _value(rng, ["5e-7", "1e-2", "1e-9", "0.02"])]
        if _maybe(rng, 0.3):
            argv += ["--road-w", _value(rng, ["1.25", "0.6", "3", "3.5", "1"])]
        if _maybe(rng, 0.2):
            argv += ["--sided", _pick(rng, ["one", "two", "two", "three"])]
        if _maybe(rng, 0.2):
            argv += ["--iso-class", _pick(rng, list("ACH") + ["Z", ""])]
        if "h2" in argv:
            # H2 with another band or waviness refits the road filters (seconds
            # to tens of seconds per fit; road.py's tests cover the fits):
            # the loop keeps H2 to the default band and waviness
            argv = [a for i, a in enumerate(argv)
                    if a not in ("--band", "--road-w") and argv[i - 1] not in ("--band", "--road-w")]
    elif cmd == "weighting":
        if _maybe(rng, 0.9):
            argv.append(_pick(rng, ["Wk", "We", "Wd", "Wk", "Wx", ""]))
        if _maybe(rng, 0.9):
            argv += ["--freqs", _value(rng, FREQS)]
    elif cmd == "check":
        if _maybe(rng, 0.4):
            argv += ["--band", _value(rng, BANDS[:3])]
        if _maybe(rng, 0.4):
            argv += ["--branches", _value(rng, ["0", "1", "3", "17", "1e3", "9" * 30])]
    elif cmd == "vehicle":
        which = _pick(rng, ["--show", "--show", "--write", "both", "none"])
        if which in ("--show", "both"):
            argv += ["--show", _pick(rng, VEHICLES)]
        if which in ("--write", "both"):
            argv += ["--write", _pick(rng, ["", "out.toml", "missing/dir/out.toml", "."])]
    if cmd in ("modes", "frf", "rms", "check") and _maybe(rng, 0.25):
        argv += ["--vehicle", _pick(rng, VEHICLES)]
    if cmd in ("modes", "frf", "rms", "weighting", "check") and _maybe(rng):
        argv.append("--json")
    if _maybe(rng, 0.05):
        argv.insert(int(rng.integers(len(argv) + 1)), _pick(rng, ["--bogus", "-x", "--", "-h"]))
    return [_preset() if a == "PRESET" else a for a in argv]


def _finite_json(text: str):
    def refuse(name):
        raise AssertionError(f"non-finite {name} in JSON")
    return json.loads(text, parse_constant=refuse)


def _check_contract(argv, code, out, err):
    where = f"argv = {argv!r}\nstatus {code}\nstdout {out[:300]!r}\nstderr {err[:600]!r}"
    assert "Traceback" not in err and "Traceback" not in out, where
    assert "internal error" not in err, where
    lines = err.splitlines()
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("hisride") and "error" in lines[0], where
        assert out == "", where
        return
    assert code == 0 or (code == 1 and argv and argv[0] == "check"), where
    assert all(x.startswith("hisride: warning: ") for x in lines), where
    if "--json" in argv and out:
        _finite_json(out)
    else:
        assert not TEXT.search(out), where


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # `vehicle --write out.toml` writes here
    return tmp_path


def test_fuzz_arguments(capsys, in_tmp):
    rng = np.random.default_rng(SEED)
    seen = {0: 0, 1: 0, 2: 0}
    for _ in range(N_ARGV):
        argv = _random_argv(rng)
        code = main(argv)
        out, err = capsys.readouterr()
        if code == 0 and ("--version" in argv or "-h" in argv):
            assert out.startswith(("hisride ", "usage:")) and err == "", (argv, out, err)
            continue
        _check_contract(argv, code, out, err)
        seen[code] += 1
    # the campaign exercises both sides of the contract
    assert seen[0] >= 40 and seen[2] >= 50, seen


_NUMBER = r"=\s*-?[0-9.]+(e[-+]?\d+)?"


def _mutate(rng, text: str) -> str:
    lines = text.splitlines()
    for _ in range(int(rng.integers(1, 4))):
        kind = _pick(rng, ["scale", "scale", "number", "number", "drop", "dup", "garble",
                           "key", "truncate", "type"])
        i = int(rng.integers(len(lines)))
        if kind == "scale":   # a plausible redesign: one number x 0.2 .. 5
            nums = [k for k, line in enumerate(lines) if re.search(_NUMBER, line)]
            if not nums:
                continue
            k = _pick(rng, nums)
            factor = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
            lines[k] = re.sub(_NUMBER, lambda m: f"= {float(m.group(0)[1:]) * factor!r}",
                              lines[k], count=1)
        elif kind == "number":
            nums = [k for k, line in enumerate(lines) if re.search(_NUMBER, line)]
            if not nums:
                continue
            k = _pick(rng, nums)
            value = _pick(rng, ["0", "-1", "1e300", "1e-300", "nan", "inf", "-inf", '"x"',
                                "true", "[]", "{}", "1e3", "5e-324", "9" * 30, "0.5", "2",
                                "1.0e6", '""'])
            lines[k] = re.sub(_NUMBER, f"= {value}", lines[k], count=1)
        elif kind == "drop":
            del lines[i]
        elif kind == "dup":
            lines.insert(i, lines[i])
        elif kind == "garble":
            lines[i] = _pick(rng, ["[", "]]", "=", "x = ", "[body", '"\\u0000" = 1',
                                   "a.b.c.d = 1", "\x00", "[[hydraulics.circuits]]"])
        elif kind == "key":
            lines[i] = re.sub(r"^(\w+)", lambda m: m.group(1)[::-1], lines[i])
        elif kind == "truncate":
            lines = lines[:i]
        elif kind == "type":
            lines[i] = lines[i].replace('"pipe"', '"valve"').replace('"valve"', '"branch"')
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def test_fuzz_vehicle_files(capsys, tmp_path):
    rng = np.random.default_rng(SEED + 1)
    base = resources.files("hisride").joinpath("presets/typical.toml").read_text("utf-8")
    seen = {0: 0, 2: 0}
    for k in range(N_TOML):
        text = _mutate(rng, base)
        path = tmp_path / f"m{k}.toml"
        path.write_text(text, encoding="utf-8")
        argv = ["modes", "--vehicle", str(path), "--json"]
        code = main(argv)
        out, err = capsys.readouterr()
        _check_contract(argv + [f"<file:\n{text}>"], code, out, err)
        assert code in seen, (code, text)
        seen[code] += 1
        if code == 0:
            data = _finite_json(out)
            assert set(data["his"]) == {"bounce", "roll", "hop_bounce", "hop_roll"}
            # the same (valid, perhaps odd) car through the FRFs
            argv = ["frf", "--freqs", "0,1,5", "--vehicle", str(path), "--json"]
            code = main(argv)
            out, err = capsys.readouterr()
            _check_contract(argv + [f"<file:\n{text}>"], code, out, err)
    assert seen[0] >= 15 and seen[2] >= 20, seen
