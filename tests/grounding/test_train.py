"""Training on a tiny generated data set: it learns, it is deterministic, it resumes, and it runs
under torchrun with two gloo processes."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from app.cli import main
from grounding.build import ModelConfig, build_models
from grounding.data import load_dataset
from grounding.train import CHECKPOINT, WEIGHTS, TrainConfig, train
from grounding.trainsets import ATTRIBUTES, attribute_labels, build_region_table, read_frame
from sim.dataset import DatasetConfig, generate_dataset

SMALL = ModelConfig(crop_size=32, feat_dim=32, word_dim=16, caption_hidden=64, spatial_hidden=32)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Eight rendered scenes of three to five objects (a few seconds)."""
    out = tmp_path_factory.mktemp("data") / "set"
    generate_dataset(DatasetConfig(scenes=8, out=out, workers=1, seed=3, min_objects=3,
                                   max_objects=5, progress=False))  # fmt: skip
    return out


def _config(data: Path, out: Path, **kw: object) -> TrainConfig:
    base = TrainConfig(data=data, out=out, caption_epochs=1, spatial_epochs=1, caption_batch=8,
                       spatial_batch=16, threads=1, progress=False, model=SMALL)  # fmt: skip
    return replace(base, **kw)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    state = torch.load(path, weights_only=True)
    return {f"{net}.{k}": v for net in ("encoder", "captioner", "spatial")
            for k, v in state[net].items()}  # fmt: skip


def _same_weights(a: Path, b: Path) -> bool:
    wa, wb = _weights(a), _weights(b)
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


def test_attribute_labels_name_each_region_and_leave_unknowns_out(tiny_data) -> None:
    ds = load_dataset(tiny_data)
    image_ids = sorted(ds.images)[:2]
    table = build_region_table(ds, image_ids, crop_size=16)
    del next(iter(ds.annotations[a] for a in table.row))["color"]  # as in RefCOCO
    labels, sizes = attribute_labels(ds, table)
    assert labels.shape == (len(table.geom), len(ATTRIBUTES)) and len(sizes) == 3
    for ann_id, row in table.row.items():
        ann = ds.annotations[ann_id]
        for k, key in enumerate(ATTRIBUTES):
            assert (labels[row, k] >= 0) == (key in ann) and labels[row, k] < sizes[k]
    same = [
        a
        for a in table.row
        if ds.annotations[a]["category_id"] == ds.annotations[next(iter(table.row))]["category_id"]
    ]
    assert len({int(labels[table.row[a], 0]) for a in same}) == 1
    for row in table.image_row.values():
        assert (labels[row] == -1).all()


@pytest.mark.slow
def test_after_a_tiny_training_nll_ranks_the_described_region_best(tiny_data, tmp_path) -> None:
    train(_config(tiny_data, tmp_path, caption_epochs=40, spatial_epochs=0, caption_lr=3e-3,
                  lr_decay=0.95))  # fmt: skip
    models = build_models(tmp_path / WEIGHTS)
    ds = load_dataset(tiny_data)
    descriptions = {r["ann_id"]: r["descriptions"] for r in ds.regions}
    hits = []
    for image_id, image in ds.images.items():
        if image["split"] != "train":
            continue
        anns = sorted(a for a, ann in ds.annotations.items() if ann["image_id"] == image_id)
        boxes = np.array([ds.annotations[a]["box"] for a in anns], np.float32)
        rgb, depth, K = read_frame(image)
        f, _, _ = models.encode_regions(rgb, depth, K, boxes)
        for i, ann in enumerate(anns):
            said = descriptions[ann][0]  # the most specific: "small red cup"
            if sum(said in descriptions[a] for a in anns) == 1:
                nll = models.captioner.nll(f, models.vocab.encode(said))
                hits.append(int(nll.argmin()) == i)
    assert len(hits) >= 10
    assert np.mean(hits) >= 0.8, hits


@pytest.mark.slow
def test_same_seed_gives_the_same_losses_and_weights(tiny_data, tmp_path) -> None:
    a = train(_config(tiny_data, tmp_path / "a"))
    b = train(_config(tiny_data, tmp_path / "b"))
    assert a["log"] == b["log"] and len(a["log"]) == 2
    assert _same_weights(tmp_path / "a" / WEIGHTS, tmp_path / "b" / WEIGHTS)
    c = train(_config(tiny_data, tmp_path / "c", seed=1))
    assert c["log"] != a["log"]


@pytest.mark.slow
def test_resume_continues_where_the_checkpoint_stopped(tiny_data, tmp_path) -> None:
    whole = train(_config(tiny_data, tmp_path / "whole", caption_epochs=2))
    train(_config(tiny_data, tmp_path / "cut", caption_epochs=1, spatial_epochs=0))
    state = torch.load(tmp_path / "cut" / CHECKPOINT, weights_only=True)
    assert (state["stage"], state["epoch"]) == (1, 1) and "optimizer" in state
    resumed = train(_config(tiny_data, tmp_path / "cut", caption_epochs=2, resume=True))
    assert resumed["log"] == whole["log"]
    assert _same_weights(tmp_path / "whole" / WEIGHTS, tmp_path / "cut" / WEIGHTS)


@pytest.mark.slow
def test_train_runs_under_torchrun_with_two_gloo_processes(tiny_data, tmp_path) -> None:
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "app.cli", "train", "--data", str(tiny_data), "--out", str(tmp_path),
           "--epochs", "1", "--threads", "1", "--quiet"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("wrote ") == 1  # only rank 0 reports and writes
    models = build_models(tmp_path / WEIGHTS)
    assert models.config == ModelConfig()
    state = torch.load(tmp_path / CHECKPOINT, weights_only=True)
    assert (state["stage"], state["epoch"]) == (2, 1)


def test_train_names_a_missing_data_folder(tmp_path, capsys) -> None:
    code = main(["train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "does not exist" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
