"""Lift-splat's optional depth supervision (`model.losses.depth`, `data.depth`): the camera's depth
per feature pixel lands in the bins lift-splat lifts to, a data set with the field has its own
digest and the same bytes otherwise, the loss trains the depth head, and with the switch off the
model is the one it was."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace as NS

import numpy as np
import pytest
import torch

from benchmark.config import ConfigError, compose
from benchmark.data.collection import collect
from benchmark.data.dataset import DEPTH, FIELDS, SequenceDataset, ShardError
from benchmark.models.lift_splat import LiftConfig, cell_index, depth_bin, depth_values, lift_points
from benchmark.models.registry import build_model, model_config
from benchmark.profiles import get_profile, profile_from
from benchmark.sensors.camera import CameraConfig, CameraRenderer, extrinsics, intrinsics, project
from benchmark.sensors.camera.scene import BODY_HEIGHT
from benchmark.sensors.suite import DEPTH_STRIDE, block_depth
from benchmark.sim.env import road_map_of
from benchmark.sim.weather import WEATHERS
from benchmark.train.loop import check_config, collate

TINY = replace(get_profile("ci").data, episodes=2, frames=25)
DEPTH_ON = ("+data.depth=true", "+model.losses.depth=1.0")


@pytest.fixture(scope="module")
def data_sets(tmp_path_factory) -> dict[bool, object]:
    """The tiny ci data set without and with the depth field, keyed by `depth`."""
    out = tmp_path_factory.mktemp("data")
    return {depth: collect(replace(TINY, depth=depth), out, workers=1, quiet=True) for depth in (False, True)}


def depth_losses(model, batch: dict, steps: int) -> tuple[float, float]:
    """The depth loss at the first and the last of `steps` AdamW steps on one batch."""
    opt = torch.optim.AdamW(model.parameters(), 1e-3)
    seen = []
    for _ in range(steps):
        losses = model.losses(batch)
        opt.zero_grad()
        losses["total"].backward()
        opt.step()
        seen.append(float(losses["depth"].detach()))
    return seen[0], seen[-1]


def test_block_depth_is_each_blocks_median_with_the_sky_at_inf():
    depth = np.arange(16 * 24, dtype=np.float32).reshape(16, 24)
    depth[:8, 8:16] = np.inf  # a block of sky
    depth[8:12, 16:24] = np.inf  # half a block of sky
    out = block_depth(depth)
    assert out.shape == (2, 3) and out.dtype == np.float16
    assert out[0, 0] == np.float16(np.median(depth[:8, :8]))
    assert np.isinf(out[0, 1]) and np.isinf(out[1, 2]) and np.isfinite(out[1, 1])


def test_a_cars_rear_face_the_ground_and_the_sky_land_in_their_bins():
    """Small's camera, a car straight ahead whose rear face stands 6 m in front of the camera:
    the feature pixels that see only its body's rear face take bin 5 (6 m), the sky's the far
    bin, and each ground row the bin of the flat ground's depth at its centre (to a bin)."""
    camera, lift = CameraConfig.at_resolution(150, 240), LiftConfig()
    renderer = CameraRenderer(road_map_of("Town05"), camera)
    ego = np.array([40.0, 121.25])
    car = NS(position=ego + [7.0, 0.0], heading=0.0, LENGTH=5.0, WIDTH=2.0, color=(200, 40, 40), id=1)
    world = NS(ego=NS(position=ego, heading=0.0), cars=[car], crowd=NS(people=[]), obstacles=[], signals=None,
               weather=WEATHERS["ClearNoon"], seed=0, time=0.0, ticks=0)
    buffers: dict = {}
    _, labels = renderer.render(world, labels=True, buffers=buffers)
    bins = depth_bin(lift, torch.from_numpy(block_depth(buffers["depth"]).astype(np.float32))).numpy()
    h, w = (n // DEPTH_STRIDE for n in camera.shape)
    assert bins.shape == (h, w)
    blocks = labels.reshape(h, DEPTH_STRIDE, w, DEPTH_STRIDE).transpose(0, 2, 1, 3).reshape(h, w, -1)
    rear = 7.0 - 2.5 - camera.position[0]
    assert depth_values(lift)[5] == rear
    uv, _ = project(np.array([[ego[0] + 4.5, ego[1], BODY_HEIGHT]]), camera, ego, 0.0)
    rows = np.arange(h)[:, None] * DEPTH_STRIDE >= uv[0, 1]  # blocks below the body's top edge
    rear_face = (blocks == 1).all(-1) & rows
    assert rear_face.sum() >= 2 and (bins[rear_face] == 5).all()
    assert (bins[0] == lift.depth_bins - 1).all()  # the top row is sky
    K = intrinsics(camera)
    for r in range(h):
        v = (r + 0.5) * DEPTH_STRIDE
        ground = ((blocks[r] == 0).all(-1)) & np.isfinite(buffers["depth"][r * DEPTH_STRIDE:(r + 1) * DEPTH_STRIDE]
                                                           ).all(0).reshape(w, DEPTH_STRIDE).all(-1)
        if v <= K[1, 2] + DEPTH_STRIDE or not ground.any():
            continue
        ahead = np.linspace(1.0, 100.0, 99001)
        uv, d = project(np.stack([ahead, np.zeros_like(ahead), np.zeros_like(ahead)], 1), camera, np.zeros(2), 0.0)
        want = np.clip(np.round(d[np.argmin(np.abs(uv[:, 1] - v))] - lift.depth_min), 0, lift.depth_bins - 1)
        assert (np.abs(bins[r][ground] - want) <= 1).all(), (r, bins[r][ground], want)


@pytest.mark.parametrize("profile", ["ci", "small", "paper"])
def test_the_far_bin_lies_outside_every_profiles_lifting_grid(profile):
    """Why too-far depths take the far bin: what the head puts there leaves the BEV."""
    cfg = compose([f"profile={profile}", "model=mile"])
    camera, lift = profile_from(cfg).sensors.camera, model_config(cfg.model)[1].lift
    h, w = (n // DEPTH_STRIDE for n in camera.shape)
    points = lift_points(lift, intrinsics(camera), extrinsics(camera), (h, w), DEPTH_STRIDE)
    assert (cell_index(lift, points[-1]) == -1).all()


def test_a_depth_data_set_has_its_own_digest_and_the_same_other_bytes(data_sets):
    off, on = data_sets[False], data_sets[True]
    # Off, the digest is the one before the key existed (the committed ci records name the ci data
    # set by it: tests/test_collect.py); on, another.
    assert off.name == TINY.digest() != on.name
    assert "depth" not in json.loads((off / "config.json").read_text())["config"]
    shards = json.loads((off / "manifest.json").read_text())["shards"]
    assert shards == json.loads((on / "manifest.json").read_text())["shards"] and shards
    for shard in shards:
        names = sorted(p.name for p in (off / shard).iterdir())
        assert sorted(p.name for p in (on / shard).iterdir()) == sorted([*names, "depth.npy"])
        assert all((off / shard / n).read_bytes() == (on / shard / n).read_bytes() for n in names)
        depth = np.load(on / shard / "depth.npy")
        assert depth.dtype == np.float16 and depth.shape == (25, 5, 13)
        assert np.isinf(depth[:, 0]).all() and np.isfinite(depth[:, -1]).all()  # sky on top, ground below
    item = SequenceDataset(on, 4, fields=(*FIELDS, DEPTH))[0]
    assert item[DEPTH].shape == (4, 5, 13) and item[DEPTH].dtype == torch.float16
    with pytest.raises(ShardError, match=r"without data.depth=true"):
        SequenceDataset(off, 4, fields=(*FIELDS, DEPTH))


def test_the_depth_loss_trains_the_depth_head_and_falls(data_sets):
    cfg = compose(["profile=ci", "model.recurrent=false", *DEPTH_ON])
    torch.manual_seed(0)
    model = build_model(cfg.model, profile_from(cfg).sensors)
    assert model.fields == (*FIELDS, DEPTH)
    data = SequenceDataset(data_sets[True], 1, fields=model.fields)
    batch = collate([data[i] for i in range(0, 40, 10)], torch.device("cpu"))
    depth = model.losses(batch)["depth"]
    assert depth > 0
    depth.backward()
    head = model.encoder.image.head[-1].weight.grad
    assert head is not None and head.abs().sum() > 0  # the loss reaches the depth head ...
    assert all(p.grad is None for p in model.bev_decoder.parameters())  # ... and nothing after the lift
    first, last = depth_losses(model, batch, 10)
    assert last < 0.9 * first  # 3.79 -> 3.10 on this batch


def test_a_stride_4_depth_head_learns_each_blocks_depth_at_its_four_pixels(data_sets):
    cfg = compose(["profile=ci", "model.recurrent=false", "model.encoder.feature_stride=4", *DEPTH_ON])
    torch.manual_seed(0)
    model = build_model(cfg.model, profile_from(cfg).sensors)
    data = SequenceDataset(data_sets[True], 1, fields=model.fields)
    batch = collate([data[i] for i in range(0, 40, 10)], torch.device("cpu"))
    _, _, logits = model.embed(batch["image"].flatten(0, 1), batch["route_map"].flatten(0, 1).float(),
                               batch["speed"].flatten(0, 1), with_depth=True)
    assert logits.shape[-2:] == (10, 26) and batch[DEPTH].shape[-2:] == (5, 13)  # the ci crop, 40 x 104
    first, last = depth_losses(model, batch, 20)
    assert last < 0.9 * first


def test_with_the_switch_off_the_model_is_the_one_it_was():
    """The depth loss builds no parameter: the same seed gives the same weights, with or without
    it, and the embedding is the same whether the depth logits come out beside it."""
    models = []
    for overrides in ((), DEPTH_ON):
        cfg = compose(["profile=ci", *overrides])
        torch.manual_seed(0)
        models.append(build_model(cfg.model, profile_from(cfg).sensors).eval())
    off, on = models
    assert off.fields == FIELDS and off.cfg.losses.depth == 0.0
    assert list(off.state_dict()) == list(on.state_dict())
    assert all(torch.equal(a, b) for a, b in zip(off.state_dict().values(), on.state_dict().values()))
    g = torch.Generator().manual_seed(0)
    image, route = torch.randint(0, 255, (2, 3, 40, 104), generator=g, dtype=torch.uint8), torch.zeros(2, 32, 32)
    with torch.no_grad():
        x, r = off.embed(image, route, torch.zeros(2, 1))
        x2, r2, logits = off.embed(image, route, torch.zeros(2, 1), with_depth=True)
    assert torch.equal(x, x2) and torch.equal(r, r2) and logits.shape == (2, 37, 5, 13)


@pytest.mark.parametrize("overrides, says", [
    (["+model.losses.depth=-1", "+data.depth=true"], "model.losses.depth: the depth loss's weight"),
    (["+model.losses.depth=1"], "model.losses.depth=1 needs the data set's depth field: add +data.depth=true"),
    ([*DEPTH_ON, "model.encoder.lift=false"], "model.losses.depth needs model.encoder.lift=true"),
    (["+data.depth=3"], "data.depth: expected true or false"),
])
def test_bad_depth_settings_are_one_line_config_errors(overrides, says):
    with pytest.raises(ConfigError) as err:
        check_config(compose(["profile=ci", *overrides]))
    assert says in str(err.value) and len(str(err.value).splitlines()) == 1
