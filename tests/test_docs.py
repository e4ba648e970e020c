"""Docs that cannot drift: every count the documentation quotes about a shipped file is the
file's, the generated sections are what their script makes of the files (as the README's,
tests/test_readme.py), the docs' quick start is the README's, every page is in the site's
navigation, and no page points where users cannot follow."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def plans():
    """Every shipped study file -> its plan's counts (tdsmc.studies.make_plan)."""
    from tdsmc.studies import load_study, make_plan

    out = {}
    for f in sorted((ROOT / "studies").glob("*.toml")):
        study = load_study(f)
        plan = make_plan(study)
        out[f.stem] = {"runs": len(plan.runs), "conditions": len(plan.conditions),
                       "controllers": len(study.spec.study.controllers)}  # fmt: skip
    return out


def test_generated_doc_sections_are_what_the_files_give():
    dn = _script("docs_numbers")
    assert dn.main(["--check"]) == 0, "run python scripts/docs_numbers.py"


def test_docs_numbers_check_notices_an_edited_count(tmp_path, plans):
    dn = _script("docs_numbers")
    text = (DOCS / "studies.md").read_text()
    runs = plans["sensors"]["runs"]
    assert f"**{runs}**" in text
    (tmp_path / "studies.md").write_text(text.replace(f"**{runs}**", "**320**"))
    assert dn.main(["--check", "--docs", str(tmp_path)]) == 1
    assert dn.main(["--docs", str(tmp_path)]) == 0  # rewrites it ...
    assert (tmp_path / "studies.md").read_text() == text  # ... back to the file's count


def _texts():
    """(name, text) of every page that quotes the shipped files: docs, README, the study files'
    own comments."""
    yield "README.md", README.read_text()
    for p in sorted(DOCS.rglob("*.md")):
        yield f"docs/{p.relative_to(DOCS)}", p.read_text()
    for p in sorted((ROOT / "studies").glob("*.toml")):
        yield f"studies/{p.name}", p.read_text()


_QUOTE = re.compile(r"studies/(\w+)\.toml\b([^\n]*?)\b(\d[\d,]*) (runs|conditions)\b")
_SELF = re.compile(r"\b(\d[\d,]*) (runs|conditions)\b")


def test_every_quoted_run_count_of_a_study_file_is_its_plans(plans):
    """'studies/X.toml ... N runs' on one line anywhere in the docs or the README, and 'N runs'
    in a study file's own header comment, is the number of runs (conditions) X plans."""
    checked, wrong = 0, []
    for name, text in _texts():
        for m in _QUOTE.finditer(text):
            study, n, what = m.group(1), int(m.group(3).replace(",", "")), m.group(4)
            if study not in plans or "studies/" in m.group(2):
                continue
            checked += 1
            if n != plans[study][what]:
                wrong.append(f"{name}: {m.group(0)!r}: {study} plans {plans[study][what]} {what}")
        if name.startswith("studies/"):
            study = Path(name).stem
            header = "\n".join(ln for ln in text.splitlines() if ln.startswith("#"))
            for m in _SELF.finditer(header):
                n, what = int(m.group(1).replace(",", "")), m.group(2)
                if "held-out" in header[max(0, m.start() - 40) : m.start()]:
                    continue
                checked += 1
                if n != plans[study][what]:
                    wrong.append(f"{name}: {m.group(0)!r}: the file plans {plans[study][what]} {what}")
    assert not wrong, "\n".join(wrong)
    assert checked >= 8  # the README's three, the table's four, the files' own


def test_quoted_run_count_check_can_fail(plans):
    bad = "`studies/sensors.toml` plans 320 runs"
    m = _QUOTE.search(bad)
    assert m and int(m.group(3)) != plans["sensors"]["runs"]


def test_tuning_page_quotes_the_fair_comparison_file():
    """docs/tuning.md's budget of the fair comparison is studies/fair_comparison.toml's."""
    data = tomllib.loads((ROOT / "studies" / "fair_comparison.toml").read_text())
    tune, study = data["tune"], data["study"]
    n_ctrl, samples = len(study["controllers"]), study["samples"]
    text = re.sub(r"\s+", " ", (DOCS / "tuning.md").read_text())
    expected = [
        f"{samples} tuning conditions",
        f"on the {tune['holdout_samples']} held-out conditions",
        f"Cost: {n_ctrl} x {tune['trials']} trials x {samples} runs",
        f"then {n_ctrl * tune['holdout_samples'] * 2} held-out runs",  # paper and tuned gains
    ]
    missing = [e for e in expected if e not in text]
    assert not missing, missing
    # the [tune] table the page shows is the file's
    block = re.search(r"```toml\n(\[tune\]\n.*?)```", (DOCS / "tuning.md").read_text(), re.S)
    shown = tomllib.loads(block.group(1))["tune"]
    assert {k: tune[k] for k in shown} == shown


def test_docs_quick_start_is_the_readmes():
    def block(text):
        b = text.split("<!-- quickstart:begin")[1].split("<!-- quickstart:end -->")[0]
        return [ln for ln in b.splitlines() if ln.startswith(("pip ", "python "))]

    assert block((DOCS / "quickstart.md").read_text()) == block(README.read_text())
    assert len(block(README.read_text())) == 2


def _nav_files(nav) -> list[str]:
    out = []
    for item in nav:
        for v in item.values() if isinstance(item, dict) else [item]:
            out += _nav_files(v) if isinstance(v, list) else [v]
    return out


def test_every_page_is_in_the_sites_navigation():
    """The same rule `mkdocs build --strict` enforces in CI (validation.nav.omitted_files), here
    without mkdocs installed."""
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    nav = _nav_files(config["nav"])
    pages = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    assert sorted(nav) == pages
    assert config["strict"] is True


def test_docs_point_nowhere_a_user_cannot_follow():
    for name, text in _texts():
        assert "/work/" not in text and "../shared" not in text, name


@pytest.mark.parametrize("page", ["quickstart.md", "controllers.md", "deployment.md", "scenarios.md"])
def test_python_examples_of_the_pages_run(page, tmp_path, monkeypatch):
    """The Python blocks of these pages run as written (so they stay true)."""
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), flags=re.S)
    assert blocks
    for i, code in enumerate(blocks):
        exec(compile(code, f"{page} block {i}", "exec"), {})
