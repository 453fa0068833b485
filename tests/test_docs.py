"""The documentation states what the code does: lists generated from the code match."""
from pathlib import Path

from shearer_core import lifecycle
from shearer_core.interface import markdown_summary, markdown_table

ROOT = Path(__file__).resolve().parent.parent


def test_fmu_doc_lists_every_variable_as_the_interface_defines_it():
    assert markdown_table() in (ROOT / "docs" / "fmu.md").read_text()


def test_fmu_doc_lists_the_calls_allowed_per_state_as_the_life_cycle_table_says():
    doc = (ROOT / "docs" / "fmu.md").read_text()
    assert lifecycle.markdown_table() in doc and lifecycle.markdown_moves() in doc
    assert lifecycle.markdown_table("me") in doc and lifecycle.markdown_moves("me") in doc


def test_readme_lists_every_variable_and_starts_with_the_two_commands():
    readme = (ROOT / "README.md").read_text()
    assert markdown_summary() in readme
    first_block = readme.split("```")[1]
    assert "make demo" in first_block and "make test" in first_block
