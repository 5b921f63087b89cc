"""Build the documentation: ``python docs/api/build.py OUT`` writes the HTML site into ``OUT/html``.

The source folder Sphinx reads is assembled in ``OUT/src`` from the repository (nothing is written into
the repository): ``docs/api/index.md`` as the front page, the pages of ``docs/*.md`` with their images,
``docs/api/*.md`` (the reference, autodoc over the installed package), ``examples/notebooks/*.ipynb``
and the node reference, written from the node specs of a registry with the built-ins and the installed
plug-ins (``api/nodes.md``, a page per node in ``api/nodes/``).
Sphinx runs with ``docs/conf.py``, warnings as errors (``-W --keep-going``: every warning is listed,
then the build fails). Exit status: Sphinx's. The notebooks are executed while the site is built
(myst-nb, an error in a cell fails the build); ``MOCAPFLOW_DOCS_EXECUTE=0`` renders them as stored,
without outputs (the test of the build does so: ``tests/test_notebooks.py`` runs them already).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import textwrap
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
_MARKDOWN_PUNCTUATION = re.compile(r"([\\`*_{}\[\]<>#|~$])")


def assemble(src: Path) -> Path:
    """Copy the pages, the reference and the notebooks into ``src`` (emptied first); return ``src``."""
    if src.exists():
        shutil.rmtree(src)
    (src / "api").mkdir(parents=True)
    (src / "notebooks").mkdir()
    docs = REPO / "docs"
    for page in sorted(docs.iterdir()):
        if page.is_file() and page.suffix in (".md", ".png", ".svg"):
            shutil.copy2(page, src / page.name)
    for page in sorted((docs / "api").glob("*.md")):
        shutil.copy2(page, src / ("index.md" if page.name == "index.md" else f"api/{page.name}"))
    for book in sorted((REPO / "examples" / "notebooks").glob("*.ipynb")):
        shutil.copy2(book, src / "notebooks" / book.name)
    write_node_pages(src / "api")
    return src


def _text(text: str) -> str:
    """Plain text (a pin's or setting's help) as Markdown that shows it as written, on one line."""
    return _MARKDOWN_PUNCTUATION.sub(r"\\\1", " ".join(text.split()))


def _code(value: str) -> str:
    """``value`` as a Markdown code span inside a table cell (pipes escaped for the table)."""
    return "`" + value.replace("|", "\\|") + "`"


def _range(setting: dict) -> str:
    """A setting's accepted values: its choices, its inclusive bounds, or any value of its kind."""
    if setting["choices"] is not None:
        return "one of " + ", ".join(_code(json.dumps(c)) for c in setting["choices"])
    low, high = setting["min"], setting["max"]
    if low is not None and high is not None:
        return f"{low:g} … {high:g}"
    if low is not None:
        return f"≥ {low:g}"
    if high is not None:
        return f"≤ {high:g}"
    return "true or false" if setting["kind"] == "bool" else "any"


def node_page(spec: dict, impl: str) -> str:
    """The Markdown page of one node type: facts, the whole docstring, its pins and settings."""
    from numpydoc.docscrape_sphinx import SphinxDocString

    lines = [f"# {spec['title']}", "",
             f"- id: `{spec['id']}` (version {spec['version']})",
             f"- category: `{spec['category'] or 'none'}`; kind: {spec['kind']}",
             f"- provided by: `{spec['origin']}`; Python: `{impl}`", ""]
    if spec["doc"]:
        lines += ["## Description", "", "```{eval-rst}", str(SphinxDocString(spec["doc"])).strip(), "```", ""]
    lines += ["## Inputs", ""]
    if spec["inputs"]:
        lines += ["| pin | type | optional | help |", "| --- | --- | --- | --- |"]
        lines += [f"| `{p['name']}` | {_code(p['type'])} | {'yes' if p['optional'] else 'no'} | {_text(p['doc'])} |"
                  for p in spec["inputs"]]
    else:
        lines.append("None: the node makes its items from its settings.")
    lines += ["", "## Outputs", ""]
    if spec["outputs"]:
        lines += ["| pin | type | help |", "| --- | --- | --- |"]
        lines += [f"| `{p['name']}` | {_code(p['type'])} | {_text(p['doc'])} |" for p in spec["outputs"]]
    else:
        lines.append("None.")
    lines += ["", "## Settings", ""]
    if spec["settings"]:
        lines += ["| setting | type | default | range | help |", "| --- | --- | --- | --- | --- |"]
        lines += [f"| `{s['name']}` | {s['kind']} | {_code(json.dumps(s['default']))} | {_range(s)} | "
                  f"{_text(s['doc'])} |" for s in spec["settings"]]
    else:
        lines.append("None.")
    return "\n".join(lines) + "\n"


def write_node_pages(api: Path) -> list[str]:
    """Write ``api/nodes.md`` (every registered node by category) and ``api/nodes/<id>.md``; return the ids.

    The registry is a new one with the built-ins and every installed plug-in
    (:func:`mocapflow.open_registry`), so the pages list what the editor's palette and
    ``mocapflow run`` offer in this environment.
    """
    import mocapflow
    from mocapflow.flow.catalog import Catalog

    registry = mocapflow.open_registry()
    (api / "nodes").mkdir(parents=True, exist_ok=True)
    by_category: dict[str, list[dict]] = defaultdict(list)
    for spec in Catalog(registry):
        entry = spec.to_dict(registry)
        impl = f"{spec.impl.__module__}.{spec.impl.__qualname__}"
        (api / "nodes" / f"{spec.id}.md").write_text(node_page(entry, impl), encoding="utf-8")
        by_category[spec.category or "none"].append(entry)
    index = ["# Nodes", "", textwrap.fill(
        "Every node type the editor's palette, saved graphs and `mocapflow run` know here: the built-in library "
        "and the installed plug-ins. These pages are written from the node specs when the site is built "
        "(inputs and outputs with their types, settings with their defaults and ranges); a graph refers to a "
        "node by its id.", 110), "",
        "```{toctree}", ":hidden:", ":maxdepth: 1", ":glob:", "", "nodes/*", "```", ""]
    for category in sorted(by_category):
        index += [f"## {category}", "", "| id | node | kind | from |", "| --- | --- | --- | --- |"]
        index += [f"| [`{e['id']}`](nodes/{e['id']}.md) | {_text(e['title'])} | {e['kind']} | `{e['origin']}` |"
                  for e in by_category[category]]
        index.append("")
    (api / "nodes.md").write_text("\n".join(index), encoding="utf-8")
    return [e["id"] for entries in by_category.values() for e in entries]


def sphinx_command(src: Path, out: Path) -> list[str]:
    """The Sphinx command line that builds ``src`` into ``out/html`` with ``docs/conf.py``, warnings as errors."""
    return [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", "-c", str(REPO / "docs"),
            "-d", str(out / "doctrees"), str(src), str(out / "html")]


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python docs/api/build.py OUT", file=sys.stderr)
        return 2
    out = Path(args[0]).resolve()
    src = assemble(out / "src")
    return subprocess.call(sphinx_command(src, out), cwd=out)


if __name__ == "__main__":
    sys.exit(main())
