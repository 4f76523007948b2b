"""The README's Python examples run as written, and its Quick start is intact."""
import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = "\n".join(re.findall(r"```python\n(.*?)```", README, re.S))
    assert "hisride.lti(car)" in code
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "my_car.toml").exists()


def test_quick_start_commands():
    assert "python -m pip install . && hisride report" in README
    assert "python -m pip install '.[test]' && python -m pytest" in README
