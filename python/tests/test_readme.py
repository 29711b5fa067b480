"""The README's Python blocks run as written, from the repository root.

Each ```python block of README.md is executed in a fresh namespace with the repository root as the
working directory. A block that imports an optional extra (pandas, matplotlib) that is not
installed is skipped, saying why; at least one block needs no extra, so CI always runs one.
"""

import importlib.util
import re

import pytest

from conftest import ROOT

README = ROOT / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(), re.M | re.S)
# Module imported by a block -> the extra of python/pyproject.toml that installs it.
EXTRAS = {"pandas": "pandas", "matplotlib": "plot"}


def extras_needed(block):
    imported = set(re.findall(r"^\s*(?:import|from)\s+(\w+)", block, re.M))
    imported |= {m for line in re.findall(r"^\s*import\s+(.+)$", block, re.M)
                 for m in re.findall(r"(?:^|,)\s*(\w+)", line)}
    return sorted(imported & set(EXTRAS))


def test_the_readme_has_a_python_block_that_needs_no_extra():
    assert BLOCKS, "README.md has no ```python block"
    assert any(not extras_needed(b) for b in BLOCKS), "every block needs an optional extra"


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=lambda i: f"block{i + 1}")
def test_a_readme_python_block_runs_as_written(index, monkeypatch):
    block = BLOCKS[index]
    missing = [m for m in extras_needed(block) if importlib.util.find_spec(m) is None]
    if missing:
        why = (f"README python block {index + 1} needs {', '.join(missing)}: "
               f"pip install \"./python[{','.join(EXTRAS[m] for m in missing)}]\"")
        print(why)
        pytest.skip(why)
    monkeypatch.chdir(ROOT)
    code = compile(block, f"README.md (python block {index + 1})", "exec")
    exec(code, {"__name__": "__readme__"})
