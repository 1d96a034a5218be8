"""docs/PYTHON.md's notebook: its ```python blocks, run in order in one
namespace from a scratch directory that sees the repository's data/ (the doc
says: run from the repository root), must run without error; their asserts
check the numbers they show."""
import contextlib
import io
import os
import re

from conftest import SOURCE_DIR


def python_blocks(text):
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_python_md_examples_run(tmp_path, monkeypatch):
    with open(os.path.join(SOURCE_DIR, "docs", "PYTHON.md")) as f:
        blocks = python_blocks(f.read())
    assert len(blocks) >= 5
    os.symlink(os.path.join(SOURCE_DIR, "data"), tmp_path / "data")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    out = io.StringIO()
    for k, block in enumerate(blocks):
        with contextlib.redirect_stdout(out):
            exec(compile(block, f"docs/PYTHON.md block {k + 1}", "exec"), namespace)
    assert (tmp_path / "bay.json").exists()
    assert "position error ft" in out.getvalue()
