"""A griffe extension for the documentation site (mkdocs.yml): the docstrings are written in
reST style (``:func:`x```, ``Text::`` before a literal block); this turns them into what
mkdocstrings renders.

* ``:func:`~a.b.c``` (and ``:class:``, ``:meth:``, ``:mod:``, ``:data:``, ``:attr:``,
  ``:exc:``, ``:obj:``) -> an optional cross-reference (a link when the target is in the API
  reference, plain code otherwise; a leading ``.`` is relative to the object's module, ``~``
  shows the last name only);
* a line ending in ``::`` -> ``:`` (the indented block after it stays a code block).
"""

from __future__ import annotations

import html
import re

import griffe

#: top-level names that are other packages (left as written)
_EXTERNAL = {"numpy", "np", "scipy", "mujoco", "pinocchio", "pin", "optuna", "dask", "PIL",
             "pydantic", "typer", "matplotlib", "sqlite3", "pathlib", "typing"}
_ROLE = re.compile(r":(?:py:)?(func|class|meth|mod|data|attr|exc|obj):`(~?)([^`<>]+?)`")


def _module(obj):
    while obj is not None and not obj.is_module:
        obj = obj.parent
    return obj


def convert(text: str, module: str, package: str, scope: str | None = None) -> str:
    """``text`` with its roles as optional cross-references; ``module`` is the path of the
    module the docstring is in (for names not starting with the package's), ``package`` the
    package that a leading ``.`` is relative to, ``scope`` the class the docstring is in (for
    a bare method or attribute name)."""
    root = module.split(".")[0]

    def role(m: re.Match) -> str:
        kind, tilde, target = m.group(1), m.group(2), m.group(3).strip()
        if target.startswith("."):
            dots = len(target) - len(target.lstrip("."))
            parts = package.split(".")
            base = ".".join(parts[: max(1, len(parts) - (dots - 1))])
            ident = f"{base}.{target.lstrip('.')}"
        elif target.split(".")[0] == root or target.split(".")[0] in _EXTERNAL:
            ident = target
        elif scope and kind in ("meth", "attr"):
            ident = f"{scope}.{target}"
        else:
            ident = f"{module}.{target}"
        shown = target.lstrip(".").rsplit(".", 1)[-1] if tilde else target.lstrip(".")
        if kind in ("func", "meth") and not shown.endswith(")"):
            shown += "()"
        return (f'<autoref identifier="{html.escape(ident)}" optional>'
                f"<code>{html.escape(shown)}</code></autoref>")  # fmt: skip

    text = _ROLE.sub(role, text)
    return re.sub(r"(?m)(\S)::$", r"\1:", text)


class SphinxRoles(griffe.Extension):
    """Rewrite reST roles and literal-block markers in every docstring (see the module)."""

    def on_instance(self, *, obj, **kwargs) -> None:
        doc = getattr(obj, "docstring", None)
        if doc is None or not doc.value:
            return
        mod = _module(obj)
        if mod is None:
            return
        package = mod.path if mod.is_init_module else mod.path.rpartition(".")[0] or mod.path
        scope = obj if obj.is_class else obj.parent if obj.parent is not None and obj.parent.is_class else None
        doc.value = convert(doc.value, mod.path, package, scope.path if scope is not None else None)
