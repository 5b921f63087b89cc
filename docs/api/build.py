"""Build the documentation: ``python docs/api/build.py OUT`` writes the HTML site into ``OUT/html``.

The source folder Sphinx reads is assembled in ``OUT/src`` from the repository (nothing is written into
the repository): ``docs/api/index.md`` as the front page, the pages of ``docs/*.md`` with their images,
``docs/api/*.md`` (the reference, autodoc over the installed package) and ``examples/notebooks/*.ipynb``.
Sphinx runs with ``docs/conf.py``, warnings as errors (``-W --keep-going``: every warning is listed,
then the build fails). Exit status: Sphinx's. The notebooks are executed while the site is built
(myst-nb, an error in a cell fails the build); ``MOCAPFLOW_DOCS_EXECUTE=0`` renders them as stored,
without outputs (the test of the build does so: ``tests/test_notebooks.py`` runs them already).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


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
    return src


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
