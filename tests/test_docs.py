"""The documentation stays inside the repository and its links resolve.

Checked on README.md, ARCHITECTURE.md and every Markdown file under docs/:

- every relative link (``[text](target)``, images, reference definitions) names an existing
  file inside the repository, and its ``#anchor``, if any, a heading of that file (GitHub
  slugs, duplicate headings numbered ``-1``, ``-2`` …);
- no link leaves the repository: no absolute path, no ``../`` that climbs above the root, no
  ``file:`` URL, and http(s) only to the few reference hosts of ``ALLOWED_HOSTS``;
- no text file of the repository mentions the project's former out-of-tree specification
  (the shared folder's spec file), except this test.
"""

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: http(s) hosts a document may link to (reference sites only; preferably none is used).
ALLOWED_HOSTS = ("doi.org", "docs.python.org")
#: The out-of-tree spec's path, assembled so that this file is the only one spelling it.
FORBIDDEN = "shared/" + "SPEC.md"
_SKIP_DIRS = {
    ".git",
    ".venv",
    "venv",
    "node_modules",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
    ".hypothesis",
    ".ipynb_checkpoints",
    "build",
    "dist",
    "out",
}

_FENCE = re.compile(r"^\s*(```|~~~)")
_INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
_REFDEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
_AUTOLINK = re.compile(r"<((?:https?|file|ftp)://[^>\s]+)>")
_HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def doc_files():
    """The Markdown files whose links are checked."""
    files = [REPO / "README.md", REPO / "ARCHITECTURE.md"]
    files += sorted((REPO / "docs").rglob("*.md"))
    return files


def _prose_lines(text):
    """(line number, line) outside fenced code blocks, with inline code spans blanked."""
    fenced = False
    for n, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if fenced:
            continue
        yield n, _INLINE_CODE.sub(lambda m: " " * len(m.group(0)), line)


def slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"<[^>]+>", "", heading)  # inline HTML
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links keep their text
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)  # keeps unicode letters, digits, _ and -
    return text.replace(" ", "-")


def anchors(path):
    """Every anchor of a Markdown file (headings, with GitHub's duplicate numbering)."""
    seen = {}
    out = set()
    fenced = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if fenced:
            continue
        m = _HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        k = seen.get(base, 0)
        seen[base] = k + 1
        out.add(base if k == 0 else f"{base}-{k}")
    for m in re.finditer(r"<a\s+(?:name|id)=\"([^\"]+)\"", path.read_text(encoding="utf-8")):
        out.add(m.group(1))
    return out


def links(path):
    """(line number, target) of every link of a Markdown file."""
    out = []
    for n, line in _prose_lines(path.read_text(encoding="utf-8")):
        out += [(n, m.group(1)) for m in _LINK.finditer(line)]
        out += [(n, m.group(1)) for m in _AUTOLINK.finditer(line)]
        m = _REFDEF.match(line)
        if m:
            out.append((n, m.group(1)))
    return out


def link_problems(path, root=REPO):
    """Why each bad link of ``path`` is bad (empty when every link is fine).

    ``root`` is the repository the links must stay in (the tests use a scratch copy).
    """
    root = Path(root).resolve()
    path = Path(path).resolve()
    problems = []
    rel = path.relative_to(root)
    for n, target in links(path):
        where = f"{rel}:{n}: {target!r}"
        if not target:
            problems.append(f"{where}: empty link")
            continue
        if _SCHEME.match(target):
            scheme = target.split(":", 1)[0].lower()
            host = re.sub(r"^[a-z]+://", "", target.lower()).split("/", 1)[0].split(":")[0]
            if scheme in ("http", "https") and any(
                host == h or host.endswith("." + h) for h in ALLOWED_HOSTS
            ):
                continue
            problems.append(f"{where}: points outside the repository ({scheme} link)")
            continue
        file_part, _, anchor = target.partition("#")
        if file_part.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:[\\/]", file_part):
            problems.append(f"{where}: absolute path")
            continue
        dest = (path.parent / file_part).resolve() if file_part else path
        try:
            dest.relative_to(root)
        except ValueError:
            problems.append(f"{where}: leaves the repository")
            continue
        if not dest.exists():
            problems.append(f"{where}: no such file {dest.relative_to(root)}")
            continue
        if anchor:
            if dest.suffix.lower() != ".md" or not dest.is_file():
                problems.append(f"{where}: anchor on a file without headings")
            elif anchor not in anchors(dest):
                problems.append(
                    f"{where}: no heading with anchor #{anchor} in {dest.relative_to(root)}"
                )
    return problems


def repository_text_files():
    """The repository's files (tracked or new, not ignored), text only."""
    try:
        res = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=REPO,
            capture_output=True,
            check=True,
        )
        names = [REPO / n for n in res.stdout.decode("utf-8").split("\0") if n]
    except (OSError, subprocess.CalledProcessError):  # no git: walk the tree
        names = [
            p for p in REPO.rglob("*") if not _SKIP_DIRS.intersection(p.relative_to(REPO).parts)
        ]
    for p in names:
        if not p.is_file():
            continue
        data = p.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary
        yield p, data.decode("utf-8", errors="replace")


@pytest.mark.parametrize("path", doc_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_links_resolve_inside_the_repository(path):
    assert path.is_file(), f"{path.relative_to(REPO)} is missing"
    problems = link_problems(path)
    assert not problems, "bad links:\n" + "\n".join(problems)


def test_docs_have_an_index_reachable_from_the_readme():
    targets = {t.partition("#")[0] for _, t in links(REPO / "README.md")}
    assert "docs/README.md" in targets and "ARCHITECTURE.md" in targets
    index = {t.partition("#")[0] for _, t in links(REPO / "docs" / "README.md")}
    for page in (REPO / "docs").glob("*.md"):
        if page.name != "README.md":
            assert page.name in index, f"docs/README.md does not link to {page.name}"


def test_no_mention_of_the_out_of_tree_spec():
    me = Path(__file__).resolve()
    offenders = [
        f"{p.relative_to(REPO)}:{text[: text.index(FORBIDDEN)].count(chr(10)) + 1}"
        for p, text in repository_text_files()
        if p.resolve() != me and FORBIDDEN in text
    ]
    assert not offenders, f"mentions of {FORBIDDEN}: " + ", ".join(offenders)


def test_the_checker_catches_bad_links(tmp_path):
    """The link check can fail: a missing file, a bad anchor, an escape, an absolute path and
    a URL are each caught; links in code are ignored; good links pass."""
    root = tmp_path / "repo"
    (root / "docs").mkdir(parents=True)
    (root / "docs" / "conventions.md").write_text("# Conventions\n\n## Units\n", "utf-8")
    bad = root / "docs" / "bad.md"
    bad.write_text(
        "# Title\n\n"
        "[ok](#title) [ok](conventions.md#units) [missing](no-such-page.md)\n"
        "[anchor](conventions.md#no-such-heading) [escape](../../outside.md)\n"
        "[abs](/etc/passwd) [web](https://example.com/x)\n"
        "`[in code](ignored.md)`\n\n```\n[fenced](ignored.md)\n```\n",
        encoding="utf-8",
    )
    problems = link_problems(bad, root=root)
    joined = "\n".join(problems)
    assert len(problems) == 5, joined
    for word in (
        "no-such-page.md",
        "#no-such-heading",
        "leaves the repository",
        "absolute path",
        "outside the repository",
    ):
        assert word in joined
    assert "ignored.md" not in joined and "#title" not in joined and "#units" not in joined
    good = root / "docs" / "good.md"
    good.write_text("[c](conventions.md) [u](conventions.md#units)\n", encoding="utf-8")
    assert link_problems(good, root=root) == []


def test_slugs_follow_github():
    assert slug("The paper's experiment (§8)") == "the-papers-experiment-8"
    assert slug("Gain table: `tricycle-gains/1`") == "gain-table-tricycle-gains1"
    assert slug('Reading "SPEC §N" in the code') == "reading-spec-n-in-the-code"
    assert slug("`tricycle check`") == "tricycle-check"
