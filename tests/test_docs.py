"""The documentation's links and the README's head: every relative link and image of README.md, docs/*.md and
results/README.md names a path of the repository (an anchor after it is not checked), and README.md stays short
and starts with the two commands, the second of them the test command that CI (.ci/run) runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", ROOT / "results" / "README.md", *(ROOT / "docs").glob("*.md")])
README_LINES = 160

FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
CODE = re.compile(r"`[^`\n]*`")
MARKDOWN = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HTML = re.compile(r"""\b(?:src|href)\s*=\s*["']([^"']+)["']""", re.IGNORECASE)
EXTERNAL = re.compile(r"^(?:[a-z][a-z0-9+.-]*:|//)", re.IGNORECASE)


def targets(text: str) -> list[str]:
    """The link and image targets of a Markdown page (HTML src and href included), outside code."""
    text = CODE.sub("", FENCE.sub("", text))
    return [m.group(1) for pattern in (MARKDOWN, HTML) for m in pattern.finditer(text)]


def broken(page: Path, root: Path = ROOT) -> list[str]:
    """The relative targets of ``page`` that name no path inside ``root`` (a folder, such as results/gifs/, counts)."""
    bad = []
    for target in targets(page.read_text(encoding="utf-8")):
        if EXTERNAL.match(target) or target.startswith("#"):
            continue
        path = target.split("#", 1)[0].split("?", 1)[0]
        resolved = ((root / path.lstrip("/")) if path.startswith("/") else (page.parent / path)).resolve()
        if not resolved.is_relative_to(root) or not resolved.exists():
            bad.append(target)
    return bad


def test_the_pages_exist():
    assert (ROOT / "docs" / "README.md") in PAGES
    assert all(page.is_file() for page in PAGES)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_names_a_file_of_the_repository(page):
    assert broken(page) == [], f"{page.relative_to(ROOT)} links to paths that are not in the repository"


def test_a_broken_link_is_found(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("x", encoding="utf-8")
    page.write_text(
        '[ok](there.md#part) ![no](missing.png) <img src="gone.gif"> [web](https://example.org) [top](#top)\n'
        "`[code](not-a-link.md)`\n```\n[fenced](not-a-link-either.md)\n```\n",
        encoding="utf-8",
    )
    assert targets(page.read_text(encoding="utf-8")) == [
        "there.md#part",
        "missing.png",
        "https://example.org",
        "#top",
        "gone.gif",
    ]
    assert broken(page, tmp_path.resolve()) == ["missing.png", "gone.gif"]
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "up.md").write_text("[outside](../there.md) [inside](/up.md)", encoding="utf-8")
    assert broken(repo / "up.md", repo.resolve()) == ["../there.md"]  # it exists, but not in the repository


def ci_test_command() -> str:
    """The line of .ci/run that runs the default test suite."""
    lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    runs = [line for line in lines if "python -m pytest" in line and " -m slow" not in line]
    assert len(runs) == 1, "expected one test command in .ci/run"
    return runs[0]


def test_the_readme_is_short_and_starts_with_the_two_commands():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_LINES, f"README.md has {len(lines)} lines; the reference belongs in docs/"
    assert lines[:3] == ["# navtactic", "", "```bash"]
    main, tests, end = lines[3:6]
    assert end == "```"
    assert tests == ci_test_command(), "the README's second command is not the test command .ci/run runs"
    setup = tests.rsplit(" && ", 1)[0]
    assert main.startswith(setup + " && .venv/bin/navtactic run "), "the first command sets up and runs the main job"
