"""`refground eval --phrasings heldout` end to end on a tiny generated set, with the shipped
weights: per-family Prec@1 and null rates, the absent kinds, and bad input as one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.bridge.heldout_eval import heldout_probes
from app.cli import main
from app.errors import AppError
from grounding.data import load_dataset
from grounding.probes import expected_calibration_error
from sim.dataset import DatasetConfig, generate_dataset
from sim.dataset.heldout import ABSENT_KINDS


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("heldout") / "set"
    generate_dataset(
        DatasetConfig(
            scenes=1, out=out, workers=1, seed=3, min_objects=4, max_objects=5, progress=False
        )
    )
    return out


def _eval(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["eval", "--phrasings", "heldout", "--quiet", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_heldout_eval_reports_every_family_and_absent_kind(
    data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _eval(capsys, "--data", str(data), "--split", "all", "--json")
    assert code == 0
    report = json.loads(out)
    probes = heldout_probes(load_dataset(data), "all")
    present = [p for p in probes if p.truth is not None]
    assert set(report["proposals"]) == {"gt", "segment"}
    for source in ("gt", "segment"):
        cell = report["proposals"][source]
        assert cell["total"] == len(present)
        assert set(cell["families"]) == {p.family for p in present}
        assert set(cell["absent"]) == set(ABSENT_KINDS)
        assert sum(f["total"] for f in cell["absent"].values()) == len(probes) - len(present)
        assert 0.0 <= cell["prec"] <= cell["ranked_first"] <= 1.0
        # Negations' excluded objects as the answer, typos read as meant (None without any).
        assert {"excluded_answer", "read_right", "family_ece"} <= set(cell)
        for family in cell["families"].values():
            assert family["hits"] <= family["total"]


def test_heldout_sentences_are_the_same_every_run(data: Path) -> None:
    ds = load_dataset(data)
    assert heldout_probes(ds, "all") == heldout_probes(ds, "all")


def test_table_names_the_families_and_the_absent_kinds(
    data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _eval(capsys, "--data", str(data), "--split", "all", "--proposals", "gt")
    assert code == 0
    assert "Held-out phrasings" in out and "all present" in out
    for kind in ABSENT_KINDS:
        assert kind in out


def test_calibrate_with_heldout_is_refused_in_one_line(
    data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _eval(capsys, "--data", str(data), "--calibrate")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--phrasings heldout" in err


def test_expected_calibration_error_of_calibrated_and_overconfident_scores() -> None:
    calibrated = [(0.25, i % 4 == 0) for i in range(400)] + [
        (0.95, i % 20 != 0) for i in range(400)
    ]
    assert expected_calibration_error(calibrated) == pytest.approx(0.0)
    assert expected_calibration_error([(0.9, False)] * 10 + [(0.9, True)] * 10) == pytest.approx(
        0.4
    )


def test_a_set_without_meanings_is_refused_in_one_sentence(data: Path) -> None:
    ds = load_dataset(data)
    for ref in ds.refs:
        for s in ref["sentences"]:
            s.pop("meaning")
    with pytest.raises(AppError, match="carry no meaning"):
        heldout_probes(ds, "all")
