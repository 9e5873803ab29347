"""Every relative link in README.md, CHANGELOG.md and docs/**/*.md points to a file that exists,
and a link to a heading (`page.md#anchor`) to a heading that exists (GitHub's anchor rules)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Pages the documentation links to that are written with the features they describe. Each may be
#: absent (its links are then not followed); once it exists it is checked like every other page.
PENDING = frozenset({"docs/segmentation.md", "docs/catalogue.md", "docs/guarantees.md",
                     "docs/photo-calibration.md", "docs/summarize.md", "docs/c3d.md"})

LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~)")


def pages() -> list[Path]:
    out = [ROOT / "README.md", ROOT / "CHANGELOG.md"]
    out += sorted((ROOT / "docs").rglob("*.md"))
    return [p for p in out if p.is_file()]


def prose(text: str) -> str:
    """The text without fenced code blocks and inline code (links there are not links)."""
    keep, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            keep.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(keep)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link in a heading: its text
    text = text.lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading anchor of a page, with GitHub's -1, -2 suffixes for repeats."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    fenced = False
    for line in page.read_text(encoding="utf-8").splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        m = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            out.add(base if n == 0 else f"{base}-{n}")
            seen[base] = n + 1
    out |= set(re.findall(r"<a\s+(?:id|name)=\"([^\"]+)\"", page.read_text(encoding="utf-8")))
    return out


def links(page: Path) -> list[str]:
    return [t for t in LINK.findall(prose(page.read_text(encoding="utf-8")))
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t, re.I)]  # http:, https:, mailto:...


def rel(p: Path, root: Path = ROOT) -> str:
    return p.resolve().relative_to(root.resolve()).as_posix()


def broken(page: Path, root: Path = ROOT) -> list[str]:
    """The links of ``page`` that do not resolve, each with the reason."""
    bad = []
    for target in links(page):
        path_part, _, anchor = target.partition("#")
        dest = page if not path_part else (page.parent / path_part)
        try:
            name = rel(dest, root)
        except ValueError:
            bad.append(f"{target} (outside the repository)")
            continue
        if not dest.exists():
            if name not in PENDING:
                bad.append(f"{target} (no such file)")
            continue
        if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target} (no heading with anchor #{anchor})")
    return bad


@pytest.mark.parametrize("page", pages(), ids=rel)
def test_relative_links_resolve(page):
    assert broken(page) == []


def test_the_link_checker_finds_broken_links(tmp_path):
    """The checker itself: a broken anchor, a missing page and a way out are found; code is not."""
    page = ROOT / "docs" / "index.md"
    assert page.is_file() and links(page), "the docs index has links"
    assert slug("4. Where E and φ come from") == "4-where-e-and-φ-come-from"
    assert slug("`isocorrect apply`: correct sessions") == "isocorrect-apply-correct-sessions"
    assert slug("Limb weight and the ergometer's model (`gravity`)") == \
        "limb-weight-and-the-ergometers-model-gravity"
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "physics.md").write_text("# Physics\n\n## 1. Frames\n", encoding="utf-8")
    probe = tmp_path / "docs" / "probe.md"
    probe.write_text("# Probe\n\n[a](physics.md#no-such-heading) [b](missing-page.md) "
                     "[c](#probe) [d](https://example.org/x.md) `[e](inline-code.md)` "
                     "[g](physics.md#1-frames) [h](catalogue.md) [i](../../outside.md)\n\n"
                     "```\n[f](fenced.md)\n```\n", encoding="utf-8")
    assert broken(probe, tmp_path) == [
        "physics.md#no-such-heading (no heading with anchor #no-such-heading)",
        "missing-page.md (no such file)", "../../outside.md (outside the repository)"]


def test_development_page_names_every_package(root):
    """docs/development.md's layout table names every package of the library."""
    text = (root / "docs" / "development.md").read_text(encoding="utf-8")
    packages = sorted(p.parent.relative_to(root).as_posix() for p in (root / "isocorrect").glob("*/__init__.py"))
    missing = [p for p in packages if f"`{p}/`" not in text and not p.endswith("photo_page")]
    assert missing == []
