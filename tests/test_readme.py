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


# ------------------------------------------------------------------------------ quoted numbers


def _numbers_script():
    import importlib.util

    path = README.parent / "scripts" / "readme_numbers.py"
    spec = importlib.util.spec_from_file_location("readme_numbers", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_speed_is_the_stored_benchmark_json():
    """The Speed table is what scripts/readme_numbers.py makes of benchmarks/results/*.json
    (the figures are not re-timed here: only that the README quotes what was measured)."""
    rn = _numbers_script()
    benches = rn.load_benches(README.parent / "benchmarks" / "results")
    assert set(benches) == set(rn.BENCHES), "run the benchmarks: benchmarks/results/ incomplete"
    assert rn.section(README.read_text(), "speed") == rn.render_speed(benches)
    batch = benches["bench_batch"]["figures"]
    assert max(r["jobs"] for r in batch["batches"]) == 1000
    assert all(r["bit_identical_to_one_by_one"] for r in batch["batches"])


def test_readme_numbers_check_notices_an_edited_number(tmp_path):
    rn = _numbers_script()
    text = README.read_text()
    speed = rn.section(text, "speed")
    digits = re.search(r"\d+\.\d", speed).group(0)
    edited = tmp_path / "README.md"
    edited.write_text(text.replace(speed, speed.replace(digits, digits + "9", 1)))
    args = ["--summary", "", "--readme", str(edited)]
    assert rn.main(args + ["--check"]) == 1
    assert rn.main(args) == 0  # rewrites it ...
    assert rn.section(edited.read_text(), "speed") == speed  # ... back to the measured figures
    assert rn.main(args + ["--check"]) == 0


@pytest.mark.slow
def test_readme_results_match_a_fresh_reproduce(tmp_path):
    """Run the paper's reproduce (both plants) and regenerate the Results text: the README must
    be exactly that, i.e. every quoted number agrees to the precision it is printed with
    (4 significant digits for Table 2, 0.01 s, 0.001 s, 2 significant digits for %).
    About 45 s under load (figures included)."""
    from tdsmc.report import reproduce

    rn = _numbers_script()
    summary = reproduce("paper", tmp_path / "repro", progress=False)
    assert rn.section(README.read_text(), "results") == rn.render_results(summary)
