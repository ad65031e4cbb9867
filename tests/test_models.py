"""MILE's parts: shapes, the fast splat against the brute-force definition, the balanced KL
against torch.distributions, observation dropout, and every ablation switch training a step."""

import pytest
import torch
from torch.distributions import Normal, kl_divergence

from benchmark.config import ConfigError, compose
from benchmark.data.dataset import synthetic_batch
from benchmark.models.lift_splat import LiftConfig, LiftSplat, splat_reference
from benchmark.models.losses import (GREEN_AHEAD, NO_LIGHT, RED_AHEAD, LossConfig, action_loss, gaussian_kl,
                                     kl_balancing, light_state)
from benchmark.models.registry import build_model
from benchmark.models.rssm import Gaussian, Rssm, RssmConfig
from benchmark.profiles import profile_from
from benchmark.sensors.bev import GREEN_LIGHT, RED_LIGHT, ROAD, YELLOW_LIGHT, BevConfig, light_strip
from benchmark.sensors.camera import CameraConfig, extrinsics, intrinsics
from benchmark.train.loop import autocast


def fake_batch(profile, B=2, T=3, seed=0):
    return synthetic_batch(profile.sensors, B, T, seed)


def test_fast_splat_equals_brute_force():
    cam = CameraConfig.at_resolution(75, 120)
    K, M = intrinsics(cam), extrinsics(cam)
    cfg = LiftConfig(grid=24, resolution=1.6)
    h, w = cam.shape[0] // 8, cam.shape[1] // 8
    g = torch.Generator().manual_seed(0)
    features = torch.randn(2, 5, h, w, generator=g)
    depth = torch.rand(2, cfg.depth_bins, h, w, generator=g).softmax(dim=1)
    fast = LiftSplat(cfg, K, M, (h, w))(features, depth)
    slow = splat_reference(cfg, K, M, features, depth)
    assert fast.shape == (2, 5, 24, 24)
    assert torch.allclose(fast.double(), slow, atol=1e-5)
    assert fast.abs().sum() > 0


def test_kl_matches_torch_distributions():
    g = torch.Generator().manual_seed(1)
    p = Gaussian(torch.randn(4, 3, 7, generator=g), torch.rand(4, 3, 7, generator=g) + 0.1)
    q = Gaussian(torch.randn(4, 3, 7, generator=g), torch.rand(4, 3, 7, generator=g) + 0.1)
    expected = kl_divergence(Normal(p.mu, p.sigma), Normal(q.mu, q.sigma))
    assert torch.allclose(gaussian_kl(p, q), expected, atol=1e-6)
    # balancing: the value is the plain KL, summed over dims and averaged over (T, B)...
    assert torch.isclose(kl_balancing(p, q, 0.75), expected.sum(-1).mean(), atol=1e-6)
    # ...while the gradients split 0.75 to the prior and 0.25 to the posterior
    mu_p = p.mu.clone().requires_grad_()
    mu_q = q.mu.clone().requires_grad_()
    kl_balancing(Gaussian(mu_p, p.sigma), Gaussian(mu_q, q.sigma), 0.75).backward()
    ref_p, ref_q = p.mu.clone().requires_grad_(), q.mu.clone().requires_grad_()
    kl_divergence(Normal(ref_p, p.sigma), Normal(ref_q, q.sigma)).sum(-1).mean().backward()
    assert torch.allclose(mu_q.grad, 0.75 * ref_q.grad, atol=1e-6)
    assert torch.allclose(mu_p.grad, 0.25 * ref_p.grad, atol=1e-6)


def test_start_weight_counts_the_frames_that_leave_a_stop():
    """Frame 0 stands and its label accelerates (it leaves a stop); frame 1 cruises; frame 2 stands
    and brakes: only frame 0 is weighted."""
    target = torch.tensor([[0.3, 0.1], [0.3, 0.0], [-0.2, 0.0]])
    speed = torch.tensor([0.0, 3.0, 0.0])
    action = torch.zeros(3, 2)
    assert float(action_loss(action, target, speed, LossConfig())) == pytest.approx((0.4 + 0.3 + 0.2) / 3)
    weighted = action_loss(action, target, speed, LossConfig(start_weight=5.0))
    assert float(weighted) == pytest.approx((5 * 0.4 + 0.3 + 0.2) / 7)
    # `start_speed` is where standing ends: at 3.5 m/s frame 1 stands too and leaves a stop
    wider = action_loss(action, target, speed, LossConfig(start_weight=5.0, start_speed=3.5))
    assert float(wider) == pytest.approx((5 * 0.4 + 5 * 0.3 + 0.2) / 11)


def test_brake_weight_counts_the_frames_that_brake_while_moving():
    """Frame 0 moves and its label brakes; frame 1 cruises; frame 2 stands and brakes (holding,
    not braking to a stop): only frame 0 is weighted, and the start weight still counts frame 3."""
    target = torch.tensor([[-0.4, 0.0], [0.3, 0.0], [-0.2, 0.0], [0.3, 0.0]])
    speed = torch.tensor([4.0, 3.0, 0.0, 0.0])
    action = torch.zeros(4, 2)
    weighted = action_loss(action, target, speed, LossConfig(brake_weight=3.0))
    assert float(weighted) == pytest.approx((3 * 0.4 + 0.3 + 0.2 + 0.3) / 6)
    both = action_loss(action, target, speed, LossConfig(brake_weight=3.0, start_weight=5.0))
    assert float(both) == pytest.approx((3 * 0.4 + 0.3 + 0.2 + 5 * 0.3) / 10)


@pytest.mark.parametrize("field", ["start_weight", "brake_weight"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_action_weights_refuse_what_is_not_a_weight(field: str, value: float):
    with pytest.raises(ConfigError, match=f"model.losses.{field}"):
        LossConfig(**{field: value})


def test_the_own_light_is_the_nearest_light_of_the_lane_ahead():
    """Small's grid (48 x 48 at 0.8 m, 6.4 m behind): row r lies 32 - 0.8 (r + 0.5) m ahead, the lane's
    columns are 21-26. A green light far ahead behind a red one near reads red; a light beside the
    lane or behind the ego is no light of its own."""
    metres = torch.from_numpy(light_strip(BevConfig(size=48, resolution=0.8)))
    assert torch.isfinite(metres[:, 21:27]).any(0).all() and not torch.isfinite(metres[:, :20]).any()
    bev = torch.full((5, 48, 48), ROAD)
    bev[0, 5, 23], bev[0, 30, 24] = GREEN_LIGHT, RED_LIGHT  # green 27.6 m ahead, red 7.6 m
    bev[1, 5, 23] = GREEN_LIGHT
    bev[2, 30, 22] = YELLOW_LIGHT
    bev[3, 30, 10] = RED_LIGHT  # 14 m to the left
    bev[4, 45, 24] = RED_LIGHT  # behind the ego
    assert light_state(bev, metres).tolist() == [RED_AHEAD, GREEN_AHEAD, RED_AHEAD, NO_LIGHT, NO_LIGHT]


def test_the_light_head_learns_the_own_light_and_is_off_by_default():
    cfg = compose(["profile=ci", "model.losses.light=1.0"])
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors)
    batch = fake_batch(profile)
    batch["bev"][..., :, :] = ROAD
    batch["bev"][0, :, 2, profile.sensors.bev.size // 2] = RED_LIGHT  # the lane ahead of window 0, every frame
    losses = model.losses(batch)
    assert float(losses["light"].detach()) > 0 and "light" in model(batch)
    losses["total"].backward()
    assert model.light_head.weight.grad.abs().sum() > 0
    off = build_model(compose(["profile=ci"]).model, profile.sensors)
    assert off.light_head is None and "light" not in off.losses(fake_batch(profile))
    with pytest.raises(ConfigError, match="model.losses.light"):
        LossConfig(light=-1.0)


def test_sigma_and_observation_dropout_frequency():
    torch.manual_seed(0)
    rssm = Rssm(RssmConfig(hidden=16, state=8, action_embedding=4, observation_dropout=0.25), embedding=12)
    T, B = 800, 3
    rollout = rssm(torch.randn(T, B, 12), torch.randn(T, B, 2), dropout=True)
    assert rollout.h.shape == (T, B, 16) and rollout.s.shape == (T, B, 8)
    assert (rollout.prior.sigma >= 0.1).all() and (rollout.prior.sigma <= 2.1).all()
    assert not rollout.dropped[0]  # never at t = 0
    rate = rollout.dropped[1:].float().mean().item()
    assert abs(rate - 0.25) < 4 * (0.25 * 0.75 / (T - 1)) ** 0.5, rate  # within 4 binomial sigmas
    assert not rssm(torch.randn(T, B, 12), torch.randn(T, B, 2), dropout=False).dropped.any()


@pytest.mark.parametrize("spatial", [None, (4, 3, 3)])
def test_the_posterior_starts_at_the_sigma_asked_for(spatial):
    """posterior_sigma_init sets the posterior's sigma at initialisation (the prior keeps the
    paper's 1.1 +- the inputs' spread); off (None), the paper's initialisation."""
    torch.manual_seed(0)
    emb = torch.randn(50, 2, 12) if spatial is None else torch.randn(50, 2, 12, 3, 3)
    cfg = dict(hidden=16, state=8, action_embedding=4, spatial=spatial)
    rollout = Rssm(RssmConfig(**cfg, posterior_sigma_init=0.15), embedding=12)(emb, torch.randn(50, 2, 2))
    assert abs(rollout.posterior.sigma.mean().item() - 0.15) < 0.02
    assert rollout.prior.sigma.mean().item() > 0.5
    paper = Rssm(RssmConfig(**cfg), embedding=12)(emb, torch.randn(50, 2, 2))
    assert paper.posterior.sigma.mean().item() > 0.5
    with pytest.raises(ConfigError, match="posterior_sigma_init: a sigma between 0.1 and 2.1"):
        RssmConfig(posterior_sigma_init=0.05)


@pytest.mark.parametrize("overrides", [
    [],
    ["+model.rssm.posterior_sigma_init=0.15"],  # the posterior starts nearly deterministic
    ["model.encoder.lift=false"],  # no 3D lifting
    ["model.recurrent=false", "train.sequence_length=1"],  # single frame
    ["model.losses.kl=0.0"],  # no prior/posterior matching
    ["model.losses.segmentation=0.0", "model.losses.centre=0.0", "model.losses.offset=0.0"],  # no segmentation
    ["model.rssm.spatial=[16,6,6]"],  # spatial latent state
    ["model.losses.image=1.0"],  # the optional image decoder
    ["+model.speed_input=false"],  # the speed zeroed
    ["+model.route_to_encoder=false"],  # the route kept out of the latent
    ["model.encoder.feature_stride=4"],  # lift-splat lifts stride-4 features
])
def test_each_ablation_builds_and_trains_one_step(overrides):
    cfg = compose(["profile=ci"] + overrides)
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors)
    batch = fake_batch(profile, T=1 if "model.recurrent=false" in overrides else 3)
    opt = torch.optim.AdamW(model.parameters(), 1e-3)
    before = [p.detach().clone() for p in model.parameters()]
    losses = model.losses(batch)
    losses["total"].backward()
    opt.step()
    assert torch.isfinite(losses["total"])
    assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
    out = model(batch)
    assert out["action"].shape == (batch["image"].shape[0] * batch["image"].shape[1], 2)
    if "bev" in out:
        s = profile.sensors.bev.size
        assert [o.shape[-1] for o in out["bev"]["segmentation"]] == [s // 4, s // 2, s]


@pytest.mark.parametrize("speed_input", [True, False])
def test_the_speed_reaches_the_action_unless_switched_off(speed_input):
    cfg = compose(["profile=ci", f"+model.speed_input={str(speed_input).lower()}"])
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors).eval()
    batch = fake_batch(profile)
    actions = []
    for v in (0.0, 8.0):
        torch.manual_seed(1)  # the same posterior samples
        with torch.no_grad():
            actions.append(model({**batch, "speed": batch["speed"] * 0 + v})["action"])
    assert torch.equal(actions[0], actions[1]) != speed_input


def test_the_route_must_reach_the_policy_or_the_latent():
    cfg = compose(["profile=ci", "model.route_to_policy=false", "+model.route_to_encoder=false"])
    with pytest.raises(ConfigError, match="route_to_encoder=false needs model.route_to_policy=true"):
        build_model(cfg.model, profile_from(compose(["profile=ci"])).sensors)


def test_tiny_training_loss_falls():
    """The same fixed batch, 30 steps: a model that learns must fit it."""
    cfg = compose(["profile=ci"])
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors)
    batch = fake_batch(profile, B=2, T=3)
    opt = torch.optim.AdamW(model.parameters(), 1e-3)
    first = None
    for _ in range(30):
        losses = model.losses(batch)
        opt.zero_grad()
        losses["total"].backward()
        opt.step()
        first = first or float(losses["total"].detach())
    assert float(losses["total"].detach()) < 0.5 * first


def test_one_training_step_of_the_paper_profile():
    """The paper configuration is wired: 320x832 images, 192x192 BEV, h 1024, batch 1."""
    cfg = compose(["profile=paper"])
    profile = profile_from(cfg)
    torch.manual_seed(0)
    model = build_model(cfg.model, profile.sensors)
    assert sum(p.numel() for p in model.parameters()) > 80e6
    batch = fake_batch(profile, B=1, T=2)
    opt = torch.optim.AdamW(model.parameters(), 1e-4)
    with autocast(torch.device("cpu"), "auto"):  # bf16 where the CPU has it, as training
        losses = model.losses(batch)
    losses["total"].backward()
    opt.step()
    assert torch.isfinite(losses["total"])
    assert batch["image"].shape[-2:] == (320, 832)


def _called(model, cls) -> int:
    """How many times modules of type `cls` run in one forward pass of `model`."""
    calls = []
    handles = [m.register_forward_hook(lambda *a: calls.append(1)) for m in model.modules() if isinstance(m, cls)]
    return handles, calls


@pytest.mark.parametrize("switch", ["lift", "single_frame", "kl", "segmentation", "spatial"])
def test_each_paper_ablation_switch_changes_what_the_model_computes(switch):
    """Each of Table 2's and Figure 3's switches, against the default model: it must remove (or
    reshape) what it names, so a switch that became a no-op fails here."""
    from benchmark.models.decoder import StyleDecoder
    from benchmark.models.lift_splat import LiftSplat

    overrides = {"lift": ["model.encoder.lift=false"], "single_frame": ["model.recurrent=false"],
                 "kl": ["model.losses.kl=0.0"], "spatial": ["model.rssm.spatial=[16,6,6]"],
                 "segmentation": ["model.losses.segmentation=0.0", "model.losses.centre=0.0",
                                  "model.losses.offset=0.0"]}[switch]
    runs = {}
    for name, extra in (("default", []), ("switched", overrides)):
        cfg = compose(["profile=ci", *extra])
        profile = profile_from(cfg)
        torch.manual_seed(0)
        model = build_model(cfg.model, profile.sensors)
        batch = fake_batch(profile, T=1 if switch == "single_frame" else 3)
        handles, splats = _called(model, LiftSplat)
        handles2, decoders = _called(model, StyleDecoder)
        out, losses = model(batch), model.losses(batch)
        for h in handles + handles2:
            h.remove()
        weights = cfg.model.losses
        rest = sum(float(getattr(weights, k)) * float(v.detach()) for k, v in losses.items() if k not in ("total", "kl"))
        runs[name] = {"splats": len(splats), "decoders": len(decoders), "prior": "prior" in out,
                      "latent_dims": out["latent"].dim(), "bev": "bev" in out,
                      "kl_in_total": "kl" in losses
                      and float(losses["total"].detach()) - rest > 1e-3 * float(losses["kl"].detach()) / 2}
    default, switched = runs["default"], runs["switched"]
    assert default["splats"] > 0 and default["prior"] and default["bev"] and default["kl_in_total"]
    assert default["latent_dims"] == 2
    changed = {"lift": switched["splats"] == 0, "single_frame": not switched["prior"],
               "kl": not switched["kl_in_total"], "segmentation": not switched["bev"] and switched["decoders"] == 0,
               "spatial": switched["latent_dims"] == 4}[switch]
    assert changed, f"{switch}: {switched}"
