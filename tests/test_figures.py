"""Every figure a notebook shows is a numbered, captioned figure with real alt text (issue 26, item 4).

A code cell whose outputs hold a PNG carries, in its metadata, ``mystnb.figure``
(``caption`` and ``name``: myst-nb renders the output as a numbered Sphinx figure)
and ``mystnb.image.alt``. myst-nb applies a cell's figure options to each of its
display outputs, so such a cell shows one image and no other display output (a
``glue`` record is hidden and does not count). A re-created thesis figure states its
thesis number once, in the caption ("Thesis Fig. 2-1: ..."), not in the plot's title.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

BOOK = Path(__file__).resolve().parents[1] / "book"
NOTEBOOKS = sorted(p for p in BOOK.glob("*.ipynb"))
_GLUE = "application/papermill.record/"
_THESIS_NUMBER = re.compile(r"Fig(?:s)?\.? ?\d+-\d+")
_TITLE_NUMBER = re.compile(r"""(?:title|suptitle)\s*[=(]\s*f?["'][^"']*Fig\.? ?\d+-\d+""")


def _figure_cells(path: Path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    for index, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        outputs = cell.get("outputs", [])
        if any("image/png" in o.get("data", {}) for o in outputs):
            yield index, cell, outputs


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_figure_is_numbered_captioned_and_described(path):
    names = []
    for index, cell, outputs in _figure_cells(path):
        where = f"{path.name} cell {index} ({cell.get('id')})"
        shown = [o for o in outputs if o["output_type"] in ("display_data", "execute_result")
                 and not all(k.startswith(_GLUE) for k in o.get("data", {}))]
        assert len(shown) == 1, f"{where}: {len(shown)} display outputs; one figure per cell"
        meta = cell["metadata"].get("mystnb", {})
        figure, image = meta.get("figure", {}), meta.get("image", {})
        caption, name, alt = figure.get("caption", ""), figure.get("name", ""), image.get("alt", "")
        assert len(caption) > 40 and name, f"{where}: no caption or name in metadata mystnb.figure"
        assert len(alt) > 30 and not alt.lower().startswith(("image", "_build", "../")), f"{where}: alt text"
        assert len(_THESIS_NUMBER.findall(caption)) <= 1 or caption.startswith("Thesis Figs."), \
            f"{where}: the thesis's figure number more than once in the caption"
        assert not _TITLE_NUMBER.search("".join(cell["source"])), \
            f"{where}: the plot's title repeats the thesis's figure number (the caption states it)"
        names.append(name)
    assert len(names) == len(set(names)), f"{path.name}: figure names repeat: {names}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_glued_figure_is_named_and_described(path):
    """A ``{glue:figure}`` (a redrawn thesis diagram) has a name (numbered), alt text and a caption stating
    the thesis number once."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    for index, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "markdown":
            continue
        text = "".join(cell["source"])
        for block in re.findall(r"```\{glue:figure\}.*?```", text, flags=re.S):
            where = f"{path.name} cell {index}: {block.splitlines()[0]}"
            options = dict(re.findall(r"^:(\w+):\s*(.*)$", block, flags=re.M))
            assert options.get("name") and len(options.get("alt", "")) > 30, f"{where}: needs :name: and :alt:"
            caption = "\n".join(line for line in block.splitlines()[1:-1] if not line.startswith(":"))
            assert len(_THESIS_NUMBER.findall(caption)) <= 1, f"{where}: the thesis number more than once"
