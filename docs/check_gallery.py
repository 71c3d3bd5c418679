"""Check a built documentation site: every gallery example's figures are present and non-empty.

Usage: ``python docs/check_gallery.py [docs/_build/html]`` (run by ``.ci/run`` after the build).
For each example in ``examples/plot_*.py`` the built page ``auto_examples/<name>.html`` must
exist and reference at least one figure ``_images/sphx_glr_<name>_NNN.png``, and every figure
it references must be a PNG file of more than a few hundred bytes. Exit code 1 names what is missing.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"
MIN_BYTES = 1000  # an empty 3-D axes box alone is larger; a broken or blank file is not


def problems(html: Path) -> list[str]:
    """Every missing or empty gallery figure of the site at ``html`` (empty: all present)."""
    found = []
    examples = sorted((ROOT / "examples").glob("plot_*.py"))
    if not examples:
        return ["no examples/plot_*.py found"]
    for example in examples:
        page = html / "auto_examples" / f"{example.stem}.html"
        if not page.is_file():
            found.append(f"{page}: missing (the example {example.name} was not built)")
            continue
        images = sorted(
            set(re.findall(rf"_images/(sphx_glr_{re.escape(example.stem)}_\d+\.png)", page.read_text(encoding="utf-8")))
        )
        if not images:
            found.append(f"{page}: shows no figure")
        for name in images:
            png = html / "_images" / name
            if not png.is_file():
                found.append(f"{png}: missing")
            elif png.stat().st_size < MIN_BYTES or not png.read_bytes().startswith(PNG):
                found.append(f"{png}: empty or not a PNG ({png.stat().st_size} bytes)")
    return found


def main(argv: list[str]) -> int:
    html = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "_build" / "html"
    bad = problems(html)
    for line in bad:
        print(f"check_gallery: {line}", file=sys.stderr)
    if not bad:
        n = len(list((ROOT / "examples").glob("plot_*.py")))
        print(f"check_gallery: every figure of the {n} gallery examples is present and non-empty ({html})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
