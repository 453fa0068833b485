"""docs/cosimulation.md states what the code does: its tables come from the code."""
from pathlib import Path

from shearer_core.interface import CUTTING_LOAD, HYDRAULIC_CYLINDER
from shearer_core.interface import markdown_table
from shearer_host import engines

DOC = (Path(__file__).resolve().parent.parent / "docs" / "cosimulation.md").read_text()


def test_cosimulation_doc_lists_every_variable_of_both_fmus():
    assert markdown_table(CUTTING_LOAD) in DOC
    assert markdown_table(HYDRAULIC_CYLINDER) in DOC


def test_cosimulation_doc_names_every_engine_runner():
    for name in engines.RUNNERS:
        assert f"`{name}`" in DOC or f'"{name}"' in DOC, name
