"""How a taught name follows its object from frame to frame (dialog.names.locate, Names)."""

from __future__ import annotations

from dialog.names import Names, Track, complete, locate, spoken
from grounding import Candidate


def _c(index: int, caption: str, x: float, y: float) -> Candidate:
    return Candidate((0, 0, 1, 1), (x, y, 0.03), 0.0, caption, False, index)


def test_the_proposal_near_where_it_was_is_it_its_caption_first() -> None:
    track = Track(3, (0.30, 0.40, 0.04), "yellow block")
    bowl, block = _c(0, "small bowl", 0.301, 0.401), _c(1, "small yellow cube", 0.31, 0.39)
    assert locate(track, [bowl, block]) is block  # let go in the bowl: nearer its centre
    assert locate(track, [bowl]) is bowl
    assert locate(Track(3, None, "yellow block"), [bowl, block]) is None  # in the hand


def test_with_no_caption_of_its_kind_near_the_one_of_its_size_is_it() -> None:
    # A bowl holding the yellow block captioned for it, the block half hidden as something else
    # (seed 1 of the dialogue tests): the block's box is the size it was named at, the bowl's not.
    track = Track(2, (0.317, 0.392, 0.03), "yellow block", size=29.0)
    bowl = Candidate((507, 231, 567, 280), (0.317, 0.392, 0.03), 0.0, "small yellow mug", False, 0)
    block = Candidate((527, 243, 555, 272), (0.325, 0.400, 0.05), 0.0, "small green cup", False, 1)
    assert locate(track, [bowl, block]) is block
    assert locate(Track(2, (0.317, 0.392, 0.03), "yellow block"), [bowl, block]) is bowl  # nearest


def test_knocked_away_it_is_the_one_captioned_as_it_was_else_lost() -> None:
    track = Track(4, (0.30, -0.10, 0.03), "pink ball")
    rolled = _c(2, "pink ball", 0.45, 0.10)
    assert locate(track, [_c(0, "red box", 0.2, 0.2), rolled]) is rolled
    twins = [rolled, _c(3, "pink ball", 0.1, 0.3)]
    assert locate(track, twins) is None


def test_names_follow_the_robots_actions_and_are_taken_back() -> None:
    names = Names()
    names.bind("my mug", Track(3, (0.3, 0.1, 0.05), "red mug"))
    assert names.use("pick up my coffee mug") is not None and names.use("the mug") is None
    assert names.use("put it on my left") is None and Names.unknown("grab my cup") == "my cup"
    names.picked(3)
    assert names.named() == {"my mug": (3, None)}
    names.released(3, (0.5, -0.1, 0.06))
    names.seen([_c(0, "red mug", 0.52, -0.09)])
    assert names.named()["my mug"][1] == (0.52, -0.09, 0.03)
    assert names.forget("my mug") and names.ids() == {}
    assert complete("my", "the red glass", "red cup") == "my glass"
    assert complete("anna's", None, "large yellow cube") == "anna's block"
    assert spoken("my mug") == "your mug" and spoken("anna's cup") == "Anna's cup"
