"""Each option of the ingest, dataset and sim commands appears in its doc (issue 13: options that
appear in no doc). Other areas' commands are checked by their own docs' tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from toolkit.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
DOCS = {("ingest",): "docs/ingest.md", ("dataset", "info"): "docs/ingest.md", ("dataset", "validate"): "docs/dataset.md",
        ("sim", "record"): "docs/simulator.md", ("sim", "world"): "docs/simulator.md",
        ("sim", "validate"): "docs/simulator.md", ("sim", "render"): "docs/simulator.md"}


def _sub(parser, path):
    for name in path:
        action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
        parser = action.choices[name]
    return parser


@pytest.mark.parametrize("path", sorted(DOCS))
def test_every_option_is_documented(path):
    text = (ROOT / DOCS[path]).read_text()
    p = _sub(build_parser(), path)
    missing = [o for a in p._actions for o in a.option_strings if o.startswith("--") and o != "--help" and o not in text]
    assert not missing, f"aptk {' '.join(path)}: options {missing} appear nowhere in {DOCS[path]}"
