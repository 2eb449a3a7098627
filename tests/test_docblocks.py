"""Generated blocks of the results documents: replaced wholesale, never half updated."""

import pytest

from eelsweep.docblocks import DocBlockError, fill, fill_file, markdown_table

DOC = """# Title
Prose that stays.
<!-- BEGIN generated:run (eelsweep reproduce --doc) -->
old figures
<!-- END generated:run -->
More prose.
<!-- BEGIN generated:table -->
| a |
<!-- END generated:table -->
"""


def test_fill_replaces_only_the_blocks():
    new = fill(DOC, {"run": "new figures\n", "table": "| b |"})
    assert "old figures" not in new and "| a |" not in new
    assert "new figures\n<!-- END generated:run -->" in new and "| b |\n<!-- END generated:table -->" in new
    assert new.startswith("# Title\nProse that stays.\n") and "More prose." in new
    assert fill(new, {"run": "new figures", "table": "| b |"}) == new  # idempotent


def test_fill_leaves_other_commands_blocks_alone():
    new = fill(DOC, {"run": "x"})
    assert "x\n<!-- END generated:run -->" in new and "| a |\n<!-- END generated:table -->" in new


def test_fill_refuses_mismatched_blocks():
    with pytest.raises(DocBlockError, match="no place for the generated block.s. extra"):
        fill(DOC, {"run": "x", "table": "y", "extra": "z"})
    with pytest.raises(DocBlockError, match="block 'run' has no '<!-- END generated:run -->'"):
        fill("<!-- BEGIN generated:run -->\ntext\n", {"run": "x"})


def test_fill_file_writes_whole_or_not_at_all(tmp_path):
    path = tmp_path / "DOC.md"
    path.write_text(DOC)
    with pytest.raises(DocBlockError):
        fill_file(path, {"run": "x", "elsewhere": "z"})
    assert path.read_text() == DOC
    fill_file(path, {"run": "x", "table": "y"})
    assert "x\n<!-- END generated:run -->" in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["DOC.md"]


def test_markdown_table_escapes_pipes():
    assert markdown_table(["h", "k"], [[1, "a|b"]]) == "| h | k |\n| --- | --- |\n| 1 | a/b |"
