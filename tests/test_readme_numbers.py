"""The README's number tables are the library's numbers, digit for digit.

tools/readme_tables.py regenerates the two tables that drift when the model
changes (the canonical study and the LTI convergence table); a mismatch
fails with the diff README -> library.  After a deliberate change, paste the
output of ``python tools/readme_tables.py`` into README.md.
"""
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

_spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "tools" / "readme_tables.py")
tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tables)


TABLES = {"study table": (tables.readme_study_table, tables.study_table),
          "convergence table": (tables.readme_convergence_table, tables.convergence_table)}


@pytest.fixture(scope="module")
def computed():
    return {name: make() for name, (_, make) in TABLES.items()}


@pytest.mark.parametrize("name", TABLES)
def test_readme_table_matches_library(name, computed):
    d = tables.diff(TABLES[name][0](README), computed[name], name)
    if d:
        pytest.fail(f"README.md's {name} differs from the library (regenerate with "
                    f"`python tools/readme_tables.py`):\n{d}", pytrace=False)


@pytest.mark.parametrize("name, old, new", [
    ("study table", "| 251 / 555 |", "| 251 / 556 |"),
    ("convergence table", "| 5.4 %, 3.1 deg |", "| 5.4 %, 3.2 deg |"),
])
def test_a_drifted_digit_is_caught(name, old, new, computed):
    assert old in README
    d = tables.diff(TABLES[name][0](README.replace(old, new, 1)), computed[name], name)
    lines = d.splitlines()
    assert any(x.startswith("-|") and new in x for x in lines)   # README's drifted line
    assert any(x.startswith("+|") and old in x for x in lines)   # the library's


def test_extraction_finds_whole_tables():
    """The extractor takes the full tables (header, rule, every row), no more."""
    study = tables.readme_study_table(README).splitlines()
    conv = tables.readme_convergence_table(README).splitlines()
    assert study[0] == "| | HIS | equivalent bounce | equivalent roll |" and len(study) == 9
    assert conv[0] == tables.CONVERGENCE_HEADER and len(conv) == 2 + len(tables.BRANCHES)
    assert all(line.startswith("| ") for line in study + conv)
