"""The documentation is tested: every ```python block of README.md and docs/*.md runs,
docs/cli.md documents exactly the subcommands and options of the real `egm` parser, and
docs/concepts.md shows the preset files as they are.

A block runs in a fresh temporary directory laid out like the repository's surroundings:
`scenarios/` is linked in and `../shared` points at the shared data folder, so examples
use the same relative paths as the README's commands (`../shared/datasets/intel/...`).
A block whose first line is `# needs: intel, rosbags` is skipped, with the reason, when a
dataset folder (intel, aces) or a Python module named there is missing.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
from pathlib import Path

import pytest
from egm_py.cli import build_parser

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
DATASETS = ("intel", "aces")
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def python_blocks(path: Path) -> list[tuple[int, str]]:
    """(line of the first code line, code) of every ```python block of a Markdown file."""
    blocks, code, start = [], None, 0
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if code is None and line.strip() == "```python":
            code, start = [], n + 1
        elif code is not None and line.strip() == "```":
            blocks.append((start, "\n".join(code) + "\n"))
            code = None
        elif code is not None:
            code.append(line)
    if code is not None:
        raise ValueError(f"{path}:{start - 1}: ```python block is never closed")
    return blocks


def missing_needs(code: str) -> list[str]:
    """What a block's `# needs:` line names that is not here."""
    first = code.lstrip().splitlines()[0] if code.strip() else ""
    m = re.match(r"#\s*needs:\s*(.+)", first)
    if not m:
        return []
    missing = []
    for need in (s.strip() for s in m.group(1).split(",")):
        if need in DATASETS:
            if not (SHARED / "datasets" / need).is_dir():
                missing.append(f"dataset {need} (in {SHARED / 'datasets'})")
        elif importlib.util.find_spec(need) is None:
            missing.append(f"Python module {need}")
    return missing


EXAMPLES = [(page, line, code) for page in PAGES for line, code in python_blocks(page)]


def test_blocks_and_needs_are_read_as_documented(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n```python\n# needs: aces, egm_py\nx = 1\n```\n```bash\nls\n```\n")
    assert python_blocks(page) == [(3, "# needs: aces, egm_py\nx = 1\n")]
    assert missing_needs("# needs: no_such_module_here\n") == ["Python module no_such_module_here"]
    assert missing_needs("x = 1  # needs: nothing, not on the first line\n") == []
    page.write_text("```python\nx = 1\n")
    with pytest.raises(ValueError, match="never closed"):
        python_blocks(page)


def test_there_are_examples_to_run():
    pages = {page.name for page, _, _ in EXAMPLES}
    assert {"README.md", "python.md"} <= pages, pages


def private_imports(code: str) -> list[str]:
    """The private modules or names an example imports (`_egm`, `from x import _name`)."""
    import ast

    out = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if any(p.startswith("_") for p in a.name.split("."))]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if any(p.startswith("_") for p in mod.split(".")):
                out.append(mod)
            out += [f"{mod}.{a.name}" for a in node.names if a.name.startswith("_")]
    return out


def test_private_imports_are_found():
    assert private_imports("from egm_py import _egm\nimport egm_py.nav\n") == ["egm_py._egm"]
    assert private_imports("from egm_py._egm import Slam\n") == ["egm_py._egm"]
    assert private_imports("from egm_py.mission import _free_prefix\n") == [
        "egm_py.mission._free_prefix"
    ]


@pytest.mark.parametrize(
    "page, line, code",
    EXAMPLES,
    ids=[f"{page.name}:{line}" for page, line, _ in EXAMPLES],
)
def test_example_uses_only_public_modules(page: Path, line: int, code: str):
    assert private_imports(code) == [], f"{page.name}:{line}"


@pytest.mark.parametrize(
    "page, line, code",
    EXAMPLES,
    ids=[f"{page.name}:{line}" for page, line, _ in EXAMPLES],
)
def test_example_runs(page: Path, line: int, code: str, tmp_path, monkeypatch):
    missing = missing_needs(code)
    if missing:
        pytest.skip(f"{page.name}:{line} needs {', '.join(missing)}")
    cwd = tmp_path / "repo"
    cwd.mkdir()
    (cwd / "scenarios").symlink_to(REPO / "scenarios")
    if SHARED.is_dir():
        (tmp_path / "shared").symlink_to(SHARED)
    monkeypatch.chdir(cwd)
    # Blank lines in front keep the line numbers of the page in tracebacks.
    compiled = compile("\n" * (line - 1) + code, str(page), "exec")
    exec(compiled, {"__name__": "__docs__"})


# ----- docs/cli.md against the parser -----

CLI_MD = REPO / "docs" / "cli.md"


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def arguments(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if not isinstance(a, argparse._HelpAction)]


def name_of(a: argparse.Action) -> str:
    """`--long-option` (the longest spelling) or the positional's name."""
    return max(a.option_strings, key=len) if a.option_strings else a.dest


def default_cell(a: argparse.Action) -> str:
    """What the default column of the option table must say."""
    if a.required or not a.option_strings:
        return "required"
    if isinstance(a, argparse._StoreTrueAction):
        return "off"
    if a.default is None:
        return "—"
    return f"`{a.default}`"


def sections() -> dict[str, str]:
    """Subcommand -> its section of docs/cli.md (from `## egm NAME` to the next `## `)."""
    out, name = {}, None
    for line in CLI_MD.read_text().splitlines():
        m = re.match(r"## `egm ([a-z0-9-]+)`", line)
        if m:
            name = m.group(1)
            out[name] = ""
        elif line.startswith("## "):
            name = None
        elif name is not None:
            out[name] += line + "\n"
    return out


def option_rows(section: str) -> dict[str, list[str]]:
    """Rows of the section's tables headed `| option | default | meaning |`: the first word
    of the first cell (an option or positional) -> the row's cells."""
    rows, in_table = {}, False
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("|"):
            in_table = False
        elif cells[:2] == ["option", "default"]:
            in_table = True
        elif in_table and (m := re.match(r"`([^`\s]+)[^`]*`$", cells[0])):
            rows[m.group(1)] = cells
    return rows


def test_cli_md_has_a_section_for_every_subcommand_and_no_other():
    assert set(sections()) == set(subcommands())


@pytest.mark.parametrize("command", sorted(subcommands()))
def test_cli_md_documents_every_option_with_its_default(command):
    section = sections().get(command)
    assert section is not None, f"docs/cli.md has no section ## `egm {command}`"
    rows = option_rows(section)
    actions = arguments(subcommands()[command])
    expected = {name_of(a): a for a in actions}
    missing = sorted(set(expected) - set(rows))
    assert not missing, f"egm {command}: not in docs/cli.md's table: {missing}"
    stale = sorted(set(rows) - set(expected))
    assert not stale, f"egm {command}: documented but not in the parser: {stale}"
    for name, a in expected.items():
        assert rows[name][1] == default_cell(a), (
            f"egm {command} {name}: docs/cli.md says default {rows[name][1]!r},"
            f" the parser {default_cell(a)!r}"
        )


def test_concepts_md_shows_the_preset_files_as_they_are():
    blocks, code = [], None
    for line in (REPO / "docs" / "concepts.md").read_text().splitlines():
        if code is None and line.strip() == "```json":
            code = []
        elif code is not None and line.strip() == "```":
            blocks.append(json.loads("\n".join(code)))
            code = None
        elif code is not None:
            code.append(line)
    for preset in sorted((REPO / "crates" / "egm-core" / "presets").glob("*.json")):
        assert json.loads(preset.read_text()) in blocks, f"docs/concepts.md: {preset.name} differs"
