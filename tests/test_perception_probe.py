"""The perception-only probe (benchmark.diagnostics.perception) on a tiny ci data set: it trains
MILE's camera path, lowers its segmentation loss and reports IoUs in [0, 1] and the depth head's
entropy (and with the depth loss, the depth head's scores); bad input exits 2 with one line."""

from __future__ import annotations

import json

import pytest

from benchmark.diagnostics import perception
from benchmark.sensors.bev import CLASSES

TINY = ("data.episodes=4", "data.frames=30")


def test_the_probe_trains_the_camera_path_and_scores_it(tmp_path):
    result = perception.probe("ci", 30, 0, tmp_path / "data", overrides=TINY, quiet=True)
    assert result["steps"] == 30 and result["train_frames"] == 90 and result["held_out_frames"] == 30
    assert result["loss_last"] < result["loss_first"]
    assert result["iou"] and set(result["iou"]) <= set(CLASSES)
    assert all(0.0 <= v <= 1.0 for v in result["iou"].values())
    assert result["mean_iou"] == pytest.approx(sum(result["iou"].values()) / len(result["iou"]))
    assert 0.0 < result["depth_entropy_fraction"] <= 1.0 + 1e-6
    json.dumps(result)  # what --json writes


def test_the_probe_trains_and_scores_the_depth_head_with_the_depth_loss(tmp_path):
    """With the depth field and loss on, the depth term is in the training loss and the probe
    scores the depth head on the held-out frames' true depths."""
    result = perception.probe("ci", 30, 0, tmp_path / "data", quiet=True,
                              overrides=(*TINY, "+data.depth=true", "+model.losses.depth=1.0"))
    assert result["depth_weight"] == 1.0 and result["loss_last"] < result["loss_first"]
    assert result["loss_first"] > 1.0  # the depth term's cross-entropy, about log 37 at the start, is in it
    assert 0.0 < result["depth_loss"] < 4.0 and 0.0 <= result["depth_within_1_bin"] <= 1.0
    assert 0.0 < result["depth_entropy_fraction"] < 1.0


def test_the_probe_is_mile_s_camera_path_without_its_world_model():
    """The single-frame MILE with a blank route and speed: its decoder reads the embedding of the
    image alone."""
    from benchmark.config import compose
    from benchmark.models.registry import build_model
    from benchmark.profiles import profile_from

    cfg = compose(["profile=ci", *perception.CAMERA_ONLY])
    model = build_model(cfg.model, profile_from(cfg).sensors)
    assert model.rssm is None and not model.cfg.route_to_encoder and not model.cfg.speed_input
    assert model.cfg.encoder.lift and model.cfg.losses.class_weights == (1.0, 1.0, 1.0, 2.0, 3.0, 1.0, 1.0, 1.0)


@pytest.mark.parametrize("argv, says", [(["--profile", "nope"], "--profile nope"), (["--steps", "1"], "--steps 1"),
                                        (["--profile", "ci", "--threads", "2"], "portable kernels"),
                                        (["--profile", "ci", "--steps", "5"], "warm-up"),
                                        (["--profile", "ci", "model.nope=1"], "nope"),
                                        (["--profile", "ci", "+model.losses.depth=1"], "add +data.depth=true")])
def test_bad_input_exits_2_with_one_line(argv, says, capsys, tmp_path):
    assert perception.main([*argv, "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and says in err and len(err.strip().splitlines()) == 1
