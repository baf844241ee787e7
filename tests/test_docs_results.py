"""Every result file the README and docs/ name exists, and every result file says how it was made.

The figures in README.md and docs/*.md are backed by JSON under docs/results/, docs/validation/
and benchmarks/results/. These checks fail when a referenced file is missing, when a result file
of docs/ has no command, or when a command is elided ("...") or names a path of one machine.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RESULT_DIRS = ("docs/results", "docs/validation", "benchmarks/results")
REFERENCE = re.compile(
    r"(?:docs/results|docs/validation|benchmarks/results)/[\w.\-]+\.(?:json|png)"
)
MACHINE_PATH = re.compile(r"(?<![\w.<])/(?:work|tmp|root|home)/")


def referenced_files() -> list[tuple[str, str]]:
    """``(document, path)`` for every result file a document names."""
    found = []
    for doc in DOCS:
        for match in REFERENCE.finditer(doc.read_text()):
            found.append((doc.name, match.group(0)))
    return sorted(set(found))


def result_files() -> list[Path]:
    return sorted(p for d in RESULT_DIRS for p in (ROOT / d).glob("*.json"))


def commands(value) -> list[str]:
    """Every string under a ``command`` or ``commands`` key, at any depth."""
    out = []
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "command" and isinstance(item, str):
                out.append(item)
            elif key == "commands" and isinstance(item, list):
                out.extend(c for c in item if isinstance(c, str))
            else:
                out.extend(commands(item))
    elif isinstance(value, list):
        for item in value:
            out.extend(commands(item))
    return out


def test_the_docs_name_result_files():
    assert len(referenced_files()) >= 10


@pytest.mark.parametrize(("doc", "path"), referenced_files())
def test_referenced_result_file_exists(doc, path):
    assert (ROOT / path).is_file(), f"{doc} names {path}, which is not in the repository"


@pytest.mark.parametrize("path", result_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_result_file_has_no_machine_path(path):
    text = path.read_text()
    hits = sorted(set(m.group(0) for m in MACHINE_PATH.finditer(text)))
    assert not hits, f"{path.relative_to(ROOT)} holds machine paths {hits}"


@pytest.mark.parametrize(
    "path",
    [p for p in result_files() if not p.is_relative_to(ROOT / "benchmarks")],
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_docs_result_file_has_its_full_command(path):
    found = commands(json.loads(path.read_text()))
    assert found, f"{path.relative_to(ROOT)} records no command"
    for command in found:
        assert "..." not in command and "<" not in command, f"elided command: {command}"
