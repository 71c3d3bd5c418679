"""The built documentation site (docs/_build/html, made by .ci/run before the tests): every
gallery figure is present and non-empty, and no internal link is dead. Skipped when the site has
not been built; the checkers themselves (docs/check_gallery.py, docs/check_links.py) are tested
on fake sites so they can fail."""

from __future__ import annotations

from pathlib import Path

import pytest

from support import load_script

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "_build" / "html"
check_gallery = load_script(ROOT / "docs" / "check_gallery.py")
check_links = load_script(ROOT / "docs" / "check_links.py")
EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("plot_*.py"))


@pytest.mark.skipif(not (SITE / "index.html").is_file(), reason="docs not built (sphinx-build ... docs/_build/html)")
def test_every_gallery_figure_is_in_the_built_site():
    assert check_gallery.problems(SITE) == []


@pytest.mark.skipif(not (SITE / "index.html").is_file(), reason="docs not built (sphinx-build ... docs/_build/html)")
def test_no_internal_link_of_the_built_site_is_dead():
    assert check_links.dead_links(SITE) == []


def test_the_link_checker_finds_a_dead_link_and_follows_no_external_one(tmp_path):
    (tmp_path / "guide").mkdir()
    (tmp_path / "index.html").write_text(
        '<a href="guide/page.html#top">ok</a> <a href="CONTRIBUTING.md">dead</a> '
        '<a href="https://example.org/x.html">out</a> <a href="#here">anchor</a>'
    )
    (tmp_path / "guide" / "page.html").write_text('<a href="../index.html">up</a> <a href="missing.html">dead</a>')
    assert check_links.dead_links(tmp_path) == ["guide/page.html: missing.html", "index.html: CONTRIBUTING.md"]


def test_the_gallery_holds_the_issues_examples():
    assert EXAMPLES == [
        "plot_convergence",
        "plot_ecdf_peers",
        "plot_paper_figures",
        "plot_puma_table5",
        "plot_restarts_rastrigin",
        "plot_urdf_reach",
    ]


def test_the_checker_finds_a_missing_or_empty_figure(tmp_path):
    (tmp_path / "auto_examples").mkdir()
    (tmp_path / "_images").mkdir()
    first, second, *rest = EXAMPLES
    (tmp_path / "auto_examples" / f"{first}.html").write_text(f'<img src="../_images/sphx_glr_{first}_001.png">')
    (tmp_path / "_images" / f"sphx_glr_{first}_001.png").write_bytes(b"\x89PNG\r\n\x1a\n")  # a header, no image
    (tmp_path / "auto_examples" / f"{second}.html").write_text("<p>no figure</p>")
    found = "\n".join(check_gallery.problems(tmp_path))
    assert "empty or not a PNG" in found and f"{second}.html: shows no figure" in found
    assert all(f"{name}.html: missing" in found for name in rest)
