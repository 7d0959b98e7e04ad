"""METEOR of caption vs query with WordNet synonyms, and the nltk data folder built for it."""

from __future__ import annotations

from pathlib import Path

import pytest

from grounding.meteor import LEXNAMES, arrange_nltk_data, lexnames_text, meteor, wordnet_reader

DEBIAN_WORDNET = Path("/usr/share/wordnet")
needs_wordnet = pytest.mark.skipif(
    not (DEBIAN_WORDNET / "index.sense").is_file(),
    reason="Debian wordnet-base + wordnet-sense-index are not installed",
)


def test_lexnames_table_is_wordnet_30_lexicographer_files() -> None:
    lines = lexnames_text().splitlines()
    assert len(lines) == len(LEXNAMES) == 45
    assert lines[0] == "00\tadj.all\t3"
    assert lines[6] == "06\tnoun.artifact\t1"
    assert lines[44] == "44\tadj.ppl\t3"


@needs_wordnet
def test_arranged_folder_holds_copies_not_links(tmp_path: Path) -> None:
    root = arrange_nltk_data(tmp_path / "nltk_data")
    assert root == tmp_path / "nltk_data"
    folder = root / "corpora" / "wordnet"
    assert not any(p.is_symlink() for p in folder.iterdir())
    assert (folder / "lexnames").read_text() == lexnames_text()
    assert (folder / "data.noun").stat().st_size == (DEBIAN_WORDNET / "data.noun").stat().st_size


def test_no_source_gives_no_folder(tmp_path: Path) -> None:
    assert arrange_nltk_data(tmp_path / "nltk_data", sources=(tmp_path / "nowhere",)) is None
    assert not (tmp_path / "nltk_data" / "corpora" / "wordnet").exists()


def test_identical_text_scores_near_one_and_disjoint_text_zero() -> None:
    assert meteor("small red cup", "the small red cup") > 0.7
    assert meteor("small red cup", "purple elephant") == 0.0
    assert meteor("", "red cup") == 0.0


def test_shared_words_rank_glass_above_book() -> None:
    # reference/probes.md: 0.625 vs 0.167 with nltk's meteor_score.
    assert meteor("the green glass", "the green cup") == pytest.approx(0.625)
    assert meteor("the green glass", "the blue book") == pytest.approx(1 / 6)


@needs_wordnet
def test_wordnet_synonyms_match() -> None:
    assert wordnet_reader() is not None
    # "big" and "large" share a synset; "tin" is a synonym of "can".
    assert meteor("large red cup", "big red cup") > 0.95
    assert meteor("red can", "red tin") > meteor("red can", "red box")


def test_plural_matches_singular() -> None:
    assert meteor("red cups", "red cup") > 0.9
