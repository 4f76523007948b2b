"""Regenerate the README's number tables from the library.

Two tables of README.md hold numbers that drift when the model changes:

* "The canonical study, in numbers": exact modes of the canonical car and
  its two equivalent cars, the equivalents' k_e and c_e, and the RMS values
  over 0-20 Hz on the seed paper's road by quadrature of the exact PSDs, at
  10 and 30 m/s -- computed as ``hisride report`` computes them
  (``fleet``, then ``rms_table(..., method="quadrature",
  resonances=fleet.resonances())``);
* the convergence table of "The model": ``accuracy(car, (0, 20),
  branches=N)`` (what ``hisride check --branches N`` prints, on its
  2001-point grid) for N = 0..4 on the canonical car and on
  ``tests/variants.py::long_thin``; the states column is the whole LTI model
  of the HIS car (mechanics 8 + hydraulics), ``Accuracy.n_states``, as
  ``hisride check`` reports it.

Usage::

    python tools/readme_tables.py            # print both tables
    python tools/readme_tables.py --check    # compare with README.md, exit 1 on a difference

``tests/test_readme_numbers.py`` runs the comparison.
"""
from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

STUDY_HEADING = "## The canonical study, in numbers"
CONVERGENCE_HEADER = ("| branches per pipe | HIS states | canonical, 0-20 Hz | "
                      "long thin lines (2.5 m, 10 mm), 0-20 Hz |")
SPEEDS = (10.0, 30.0)
BAND_HZ = (0.0, 20.0)
BRANCHES = (0, 1, 2, 3, 4)


def _long_thin(car):
    """tests/variants.py::long_thin (the tests' own definition, not a copy)."""
    tests = str(ROOT / "tests")
    if tests not in sys.path:
        sys.path.insert(0, tests)
    import variants
    return variants.long_thin(car)


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def study_table() -> str:
    """The table of "The canonical study, in numbers", as README.md writes it."""
    import hisride
    from hisride.ride import rms_table

    car = hisride.typical()
    fl = hisride.fleet(car)
    names = ("his", "equivalent_bounce", "equivalent_roll")
    if set(fl.vehicles) != set(names):
        raise RuntimeError(f"the canonical fleet lacks a car: {fl.errors}")
    modes = fl.all_modes
    q = rms_table(fl.vehicles, hisride.Road(), SPEEDS, BAND_HZ, method="quadrature",
                  resonances=fl.resonances()).values

    def mode(name, label):
        m = modes[name][label]
        return f"{m.f_hz:.3f} Hz, {m.zeta:.3f}"

    def equivalent(name):
        if name == "his":
            return "(HIS)"
        e = getattr(fl, name)
        return f"{e.k:,.0f} N/m, {e.c:,.0f} N s/m"

    def rms(name, key, fmt, scale=1.0):
        return " / ".join(format(scale * q[name][s][key], fmt) for s in SPEEDS)

    at = " / ".join(f"{s:g}" for s in SPEEDS)
    rows = [
        ["", "HIS", "equivalent bounce", "equivalent roll"],
        ["---"] * 4,
        ["bounce mode f_n, zeta"] + [mode(n, "bounce") for n in names],
        ["roll mode f_n, zeta"] + [mode(n, "roll") for n in names],
        ["k_e, c_e per side"] + [equivalent(n) for n in names],
        [f"Wk bounce acc. at {at} m/s [m/s^2]"] + [rms(n, "bounce_acc_wk", ".3f") for n in names],
        [f"We roll acc. at {at} m/s [rad/s^2]"] + [rms(n, "roll_acc_we", ".3f") for n in names],
        [f"tyre force at {at} m/s [N]"] + [rms(n, "tyre_force_left", ".0f") for n in names],
        [f"deflection at {at} m/s [mm]"] + [rms(n, "deflection_left", ".1f", 1e3) for n in names],
    ]
    return "\n".join(_row(r) for r in rows).replace("|  |", "| |", 1)


def _pct_deg(acc) -> str:
    def num(x):
        return f"{x:.1f}" if x >= 1 else f"{x:.2f}"
    return f"{num(100 * acc.max_mag)} %, {num(acc.max_phase_deg)} deg"


def convergence_table() -> str:
    """The convergence table of "The model", as README.md writes it."""
    import hisride
    from hisride.accuracy import accuracy
    from hisride.hydraulics.rational import DEFAULT_BRANCHES

    car = hisride.typical()
    thin = _long_thin(car)
    lines = [CONVERGENCE_HEADER, _row(["---"] * 4)]
    for n in BRANCHES:
        a = accuracy(car, BAND_HZ, branches=n)
        b = accuracy(thin, BAND_HZ, branches=n)
        if a.n_states != b.n_states:
            raise RuntimeError(f"{n} branches: {a.n_states} states on the canonical car, "
                               f"{b.n_states} on the long thin lines (one column holds both)")
        cells = [str(n), str(a.n_states), _pct_deg(a), _pct_deg(b)]
        if n == 0:
            cells[0] = "0 (one lumped R-L per pipe)"
        if n == DEFAULT_BRANCHES:
            cells = [f"**{c}**" for c in [f"{n} (default)"] + cells[1:]]
        lines.append(_row(cells))
    return "\n".join(lines)


def readme_tables() -> str:
    """Both tables as text, study first, separated by a blank line."""
    return study_table() + "\n\n" + convergence_table() + "\n"


def _block(text: str, start: int, what: str) -> str:
    """The run of table lines at or after line index ``start``."""
    lines = text.splitlines()
    i = start
    while i < len(lines) and not lines[i].startswith("|"):
        i += 1
    j = i
    while j < len(lines) and lines[j].startswith("|"):
        j += 1
    if i == j:
        raise ValueError(f"README.md: no table found for {what}")
    return "\n".join(lines[i:j])


def readme_study_table(text: str) -> str:
    """The first table after the heading "The canonical study, in numbers"."""
    lines = text.splitlines()
    if STUDY_HEADING not in lines:
        raise ValueError(f"README.md: no heading {STUDY_HEADING!r}")
    return _block(text, lines.index(STUDY_HEADING) + 1, STUDY_HEADING)


def readme_convergence_table(text: str) -> str:
    """The table whose header row is :data:`CONVERGENCE_HEADER`."""
    lines = text.splitlines()
    if CONVERGENCE_HEADER not in lines:
        raise ValueError(f"README.md: no table with the header {CONVERGENCE_HEADER!r}")
    return _block(text, lines.index(CONVERGENCE_HEADER), "the convergence table")


def diff(written: str, computed: str, name: str) -> str:
    """Unified diff README -> library ('' when they agree)."""
    return "\n".join(difflib.unified_diff(written.splitlines(), computed.splitlines(),
                                          f"README.md ({name})", f"library ({name})",
                                          lineterm=""))


def check(readme: Path = README) -> str:
    """Every difference between README.md's tables and the library's, as diffs."""
    text = readme.read_text(encoding="utf-8")
    out = [diff(readme_study_table(text), study_table(), "study table"),
           diff(readme_convergence_table(text), convergence_table(), "convergence table")]
    return "\n".join(d for d in out if d)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="compare with README.md; print the diff and exit 1 on a difference")
    args = ap.parse_args(argv)
    if args.check:
        d = check()
        print(d or "README.md tables agree with the library")
        return 1 if d else 0
    print(readme_tables(), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
