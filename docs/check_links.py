"""Check a built documentation site for dead internal links.

Usage: ``python docs/check_links.py [docs/_build/html]`` (run by ``.ci/run`` after the build).
Every relative ``href`` of every page (not the theme's static files) must name a file of the
site; links with a scheme (``https:``, ``mailto:``) are external and not followed (no network).
A README section included in a page keeps the README's links, which GitHub resolves against the
repository: one to a file the site lacks is dead here. Exit code 1 lists each dead link.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from urllib.parse import unquote

ROOT = Path(__file__).resolve().parents[1]
HREF = re.compile(r'href="([^"]*)"')
EXTERNAL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*:")


def dead_links(html: Path) -> list[str]:
    """``page: href`` for every relative link of the site at ``html`` to a missing file."""
    found = []
    for page in sorted(html.rglob("*.html")):
        if "_static" in page.relative_to(html).parts:
            continue
        for href in HREF.findall(page.read_text(encoding="utf-8", errors="replace")):
            target = unquote(href.split("#", 1)[0].split("?", 1)[0])
            if not target or EXTERNAL.match(target) or target.startswith("/"):
                continue
            if not (page.parent / target).exists():
                found.append(f"{page.relative_to(html)}: {href}")
    return found


def main(argv: list[str]) -> int:
    html = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "_build" / "html"
    found = dead_links(html)
    for line in found:
        print(f"dead link: {line}")
    print(f"{len(found)} dead internal links in {html}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
