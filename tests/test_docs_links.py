"""The documentation holds together: links, the README's size and set-up block, examples.

* every relative link of the README, the changelog and ``docs/*.md`` names a file of the
  repository, and its ``#anchor`` (if any) a heading of that file;
* no link leaves the repository: no URL, no absolute path, no ``../`` that climbs out of
  it, also not in an inline code span (the old README cited ``../shared/...`` that way);
* the README is at most 150 lines and starts with the set-up block, whose test command
  is the one ``.ci/run`` runs;
* the Python examples of the README and of ``docs/api.md`` run as they are (from a
  scratch folder that sees ``data_samples/``), and every option of the ``tin ...``
  command lines shown in the README, ``docs/cli.md`` and ``docs/tiling.md`` is in that
  command's ``--help``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", REPO / "CHANGELOG.md", *sorted((REPO / "docs").glob("*.md"))]
README_MAX_LINES = 150

_FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
_INLINE_LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
_REFERENCE_LINK = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$", re.M)
_AUTOLINK = re.compile(r"<((?:[a-z][a-z0-9+.-]*:|www\.)[^>\s]*)>", re.I)
_BARE_URL = re.compile(r"(?<![\w/])(?:https?|ftp)://\S+|(?<![\w/.])www\.\w\S*", re.I)
_CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)
_HEADING = re.compile(r"^#{1,6}[ \t]+(.+?)[ \t]*#*[ \t]*$", re.M)
_SCHEME = re.compile(r"^[a-z][a-z0-9+.-]*:", re.I)


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks (their lines kept, emptied)."""
    return _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)


def _slug(heading: str) -> str:
    """The anchor GitHub gives a heading: markup dropped, lower case, punctuation removed
    (letters, digits, ``-`` and ``_`` kept), spaces to hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = text.replace("`", "").replace("*", "").lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in ("L", "N"))
    return kept.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    anchors = set()
    for heading in _HEADING.findall(_prose(path.read_text(encoding="utf-8"))):
        slug = _slug(heading)
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        anchors.add(slug if count == 0 else f"{slug}-{count}")
    return anchors


def _links(text: str) -> list[str]:
    """Targets of the inline, reference and auto links, then any bare URL left."""
    rest = _CODE_SPAN.sub("", _prose(text))
    found = []
    for pattern in (_INLINE_LINK, _REFERENCE_LINK, _AUTOLINK):
        found += pattern.findall(rest)
        rest = pattern.sub("", rest)
    return found + _BARE_URL.findall(rest)


def link_problems(doc: Path, root: Path = REPO) -> list[str]:
    """Every broken or outward link of one Markdown file under ``root``, as
    ``file: link: why``."""

    def _inside_repo(path: Path) -> bool:
        return path.resolve().is_relative_to(root.resolve())

    text = doc.read_text(encoding="utf-8")
    name = doc.relative_to(root).as_posix()
    problems = []
    for link in _links(text):
        if _SCHEME.match(link) or link.lower().startswith("www.") or link.startswith("//"):
            problems.append(f"{name}: {link}: leaves the repository (a URL)")
            continue
        target, _, anchor = link.partition("#")
        if target.startswith("/"):
            problems.append(f"{name}: {link}: leaves the repository (an absolute path)")
            continue
        path = (doc.parent / target) if target else doc
        if not _inside_repo(path):
            problems.append(f"{name}: {link}: leaves the repository")
        elif not path.exists():
            problems.append(f"{name}: {link}: no such file")
        elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
            problems.append(f"{name}: {link}: no heading #{anchor} in {path.name}")
    # a path cited in code (`../shared/seed/x.md`) must be a file of the repository
    for _, span in _CODE_SPAN.findall(_prose(text)):
        for token in span.split():
            cited = doc.parent / token
            if token.startswith("../") and not (_inside_repo(cited) and cited.exists()):
                problems.append(f"{name}: `{token}`: cites a path outside the repository")
    return problems


def test_docs_exist() -> None:
    expected = {"api", "cli", "pipelines", "tiling", "algorithm", "benchmarks", "architecture"}
    assert expected <= {p.stem for p in (REPO / "docs").glob("*.md")}
    assert (REPO / "CHANGELOG.md").is_file()


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(REPO).as_posix())
def test_links_resolve_inside_the_repository(doc: Path) -> None:
    assert link_problems(doc) == []


def test_the_link_check_catches_broken_and_outward_links(tmp_path: Path) -> None:
    """The checker itself: each kind of bad link is reported, good ones are not."""
    root = tmp_path / "repo"
    (root / "docs").mkdir(parents=True)
    (root / "README.md").write_text("# tin\n", encoding="utf-8")
    (root / "docs" / "api.md").write_text("# API\n\n## Errors\n", encoding="utf-8")
    doc = root / "docs" / "probe.md"
    doc.write_text(
        "# Probe\n\n## A `code` heading (x)\n\n"
        "[ok](api.md) [ok](#a-code-heading-x) [ok](../README.md) [ok](api.md#errors)\n"
        "[gone](nowhere.md) [out](../../elsewhere.md) [url](https://example.org/x)\n"
        "[abs](/etc/hosts) [anchor](api.md#no-such-heading) <https://example.org>\n"
        "from `../shared/seed/delaunay_triangulation.md`\n\n"
        "```\n[ignored](inside/a/fence.md)\n```\n",
        encoding="utf-8",
    )
    problems = link_problems(doc, root)
    assert [p.split(": ")[1] for p in problems] == [
        "nowhere.md",
        "../../elsewhere.md",
        "https://example.org/x",
        "/etc/hosts",
        "api.md#no-such-heading",
        "https://example.org",
        "`../shared/seed/delaunay_triangulation.md`",
    ]


def test_readme_is_short_and_starts_with_the_set_up_commands() -> None:
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"
    assert lines[0].startswith("# tin")
    block = lines[2:6]
    assert block[0] == "```bash" and block[3] == "```", block
    assert block[1].startswith("bash .ci/setup.sh && .venv/bin/tin run pipelines/lidar_to_dem.toml")
    assert block[2].startswith("bash .ci/setup.sh && .venv/bin/python -m pytest -q -n 2")
    # CI runs the README's test command: the same one as in .ci/run
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert any(line.startswith(".venv/bin/python -m pytest -q -n 2") for line in ci)


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), re.S | re.M)


@pytest.mark.parametrize("doc", ["README.md", "docs/api.md"])
def test_python_examples_run(doc: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = _python_blocks(REPO / doc)
    assert blocks, f"{doc} has no Python example"
    (tmp_path / "data_samples").symlink_to(REPO / "data_samples")
    monkeypatch.chdir(tmp_path)
    for i, block in enumerate(blocks):
        exec(compile(block, f"{doc} example {i + 1}", "exec"), {"__name__": "__doc_example__"})
    written = {p.name for p in tmp_path.iterdir()}
    assert {"dem.tif"} <= written


def _command_lines(path: Path) -> list[str]:
    """The ``tin ...`` lines of a file's code blocks, continuation lines joined."""
    lines: list[str] = []
    for block in re.findall(
        r"^```[a-z]*\n(.*?)^```", path.read_text(encoding="utf-8"), re.S | re.M
    ):
        for line in block.splitlines():
            if line.startswith("tin "):
                lines.append(line.split("#")[0])
            elif lines and line.startswith(" ") and line.strip().startswith("["):
                lines[-1] += " " + line.split("#")[0]
    return lines


@pytest.mark.parametrize("doc", ["README.md", "docs/cli.md", "docs/tiling.md"])
def test_command_lines_match_the_help(doc: str) -> None:
    """Every ``tin COMMAND --option`` shown exists in ``tin COMMAND --help``."""
    lines = _command_lines(REPO / doc)
    assert lines, f"{doc} shows no command line"
    helps: dict[str, str] = {}
    for line in lines:
        command = line.split()[1]
        if command.startswith("-"):
            continue  # tin --version / --help
        if command not in helps:
            done = subprocess.run(
                [sys.executable, "-m", "tin", command, "--help"],
                capture_output=True,
                text=True,
                cwd=REPO,
                env={**os.environ, "PYTHONPATH": str(REPO)},
                timeout=120,
            )
            assert done.returncode == 0, f"{doc}: `{line.strip()}`: {done.stderr}"
            helps[command] = done.stdout
        for option in re.findall(r"(?<![\w-])--?[a-z][a-z-]*", line):
            assert re.search(rf"(?<![\w-]){re.escape(option)}\b", helps[command]), (
                f"{doc}: `{line.strip()}`: {option} is not an option of tin {command}"
            )
