"""The distribution carries every package of the source tree (a hand-kept
list once missed new subpackages: the installed hisride failed to import)."""
import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_distributed():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = sorted(".".join(p.parent.relative_to(ROOT).parts)
                   for p in (ROOT / "hisride").rglob("__init__.py")
                   if "__pycache__" not in p.parts)
    assert "hisride.controllers" in found and "hisride.reduce" in found
    if "packages" in conf and isinstance(conf["packages"], list):
        missing = [p for p in found if p not in conf["packages"]]
    else:
        include = conf["packages"]["find"]["include"]
        missing = [p for p in found if not any(fnmatch.fnmatchcase(p, pat) for pat in include)]
    assert not missing, f"packages not in the distribution: {missing}"
