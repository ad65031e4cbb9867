"""The training breakdown (benchmark/train/breakdown.py) accounts for every FLOP and splits time by part."""

import torch
from torch.utils.flop_counter import FlopCounterMode

from benchmark.config import compose
from benchmark.data.dataset import synthetic_batch
from benchmark.models.registry import build_model
from benchmark.profiles import profile_from
from benchmark.settings import TrainConfig
from benchmark.train.breakdown import _flops, breakdown, parts_of, table
from benchmark.train.loop import optimizer_for


def _mile():
    cfg = compose(["profile=ci", "model=mile"])
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors)
    return model, synthetic_batch(profile.sensors, 2, 4), TrainConfig(**cfg.train)


def test_flops_by_part_add_up_to_the_whole_and_go_where_the_convolutions_are():
    model, batch, _ = _mile()
    parts = parts_of(model, batch)
    assert {"encoder.image", "encoder.splat", "encoder.bev", "rssm", "bev_decoder", "policy"} <= set(parts)
    flops = _flops(model, batch, "fp32", parts)
    with FlopCounterMode(display=False) as counter:
        model.losses(batch)["total"].backward()
    assert sum(f + b for f, b in flops.values()) == counter.get_total_flops()
    image_fwd, image_bwd = flops["encoder.image"]
    assert image_fwd > 0 and image_fwd < image_bwd < 2 * image_fwd  # no input gradient for the camera
    bev_fwd, bev_bwd = flops["encoder.bev"]
    assert abs(bev_bwd - 2 * bev_fwd) / bev_fwd < 0.05  # weights and inputs both get gradients
    assert flops["encoder.splat"][0] < 0.01 * image_fwd


def test_breakdown_times_every_stage_of_an_iteration():
    model, batch, tcfg = _mile()
    b = breakdown(model, optimizer_for(model, tcfg), [batch], "fp32", load_s=0.001, grad_clip=tcfg.grad_clip, steps=2)
    assert all(r.forward_s >= 0 and r.backward_s >= 0 for r in b.parts.values())
    assert b.parts["encoder.image"].forward_s > b.parts["policy"].forward_s
    assert b.rest.forward_s >= 0 and b.optimizer_s > 0 and b.matmul_flops > 1e8
    lines = table(b)
    assert lines[1].split()[0] in {"encoder.image", "encoder.bev", "bev_decoder"}
    assert "of a 2048x2048 fp32 matmul" in lines[-1]
