"""The layers of docs/architecture.md hold: no import circle of any length among tdsmc's
modules (imports inside functions counted; only ``if TYPE_CHECKING:`` blocks exempt), every
module of one job within its size bound, and the doc's layer list the one import-linter checks
(``lint-imports`` runs the contracts of pyproject.toml in .ci/run)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "tdsmc"

#: the size bounds of issue 15 (lines): every module, and the packages cut to rooms of one job
MAX_LINES = 800
MAX_LINES_CORE = 600
CORE = ("scenario", "sim", "reference")
#: one family of compiled kernels, kept in one file on purpose (docs/architecture.md)
EXEMPT = ("robots/rbd.py",)


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("tdsmc", cache_dir=None)


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on, stack, out = set(), [], []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle(graph):
    edges = {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}
    assert _cycles(edges) == []


def test_modules_within_their_size_bounds():
    too_big = []
    for p in sorted(SRC.rglob("*.py")):
        rel = p.relative_to(SRC).as_posix()
        if rel in EXEMPT:
            continue
        n = len(p.read_text(encoding="utf-8").splitlines())
        bound = MAX_LINES_CORE if rel.split("/")[0] in CORE else MAX_LINES
        if n > bound:
            too_big.append(f"{rel}: {n} lines > {bound}")
    assert too_big == []


def _contract_layers() -> list[str]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    [layers] = [c for c in cfg["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    return [m.strip() for layer in layers["layers"] for m in re.split(r"[|:]", layer)]


def test_every_module_sits_in_a_layer_of_the_contract():
    layered = set(_contract_layers())
    top = {p.stem if p.is_file() else p.name for p in SRC.iterdir()
           if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}  # fmt: skip
    assert top - layered - {"__main__"} == set()


def test_architecture_doc_draws_the_contracts_layers():
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    block = doc.split("<!-- layers:begin -->")[1].split("<!-- layers:end -->")[0]
    drawn = re.findall(r"^\s*(\S+)", block, flags=re.M)
    names = [w.rstrip("/") for w in drawn if not w.startswith("`") and w != "```"]
    assert [n for n in names if n not in ("|",)] == _contract_layers()
