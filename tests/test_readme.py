"""The README's Python examples run as written (so they stay true)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_quick_start_with_two_commands():
    text = README.read_text()
    block = text.split("<!-- quickstart:begin -->")[1].split("<!-- quickstart:end -->")[0]
    cmds = [ln for ln in block.splitlines() if ln.startswith(("pip ", "python "))]
    assert len(cmds) == 2
    assert "tdsmc reproduce" in cmds[0] and "pytest" in cmds[1]


@pytest.mark.slow
@pytest.mark.parametrize("i", range(2))
def test_readme_python_examples_run(i, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = _python_blocks()
    assert len(blocks) == 2
    exec(compile(blocks[i], f"README block {i}", "exec"), {})
