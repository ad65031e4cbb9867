"""The training loop for real on the ci profile: a SIGKILLed run resumes to the same final
loss as an uninterrupted one, a NaN loss stops with a named error and keeps the checkpoint, and
each deployment mode drives."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from benchmark.config import ConfigError, compose
from benchmark.evaluate.agents import MileAgent, load_checkpoint
from benchmark.evaluate.closed_loop import drive_route, drive_routes
from benchmark.models.losses import LossConfig
from benchmark.sensors.bev import CLASSES
from benchmark.train.loop import (CHECKPOINT, TrainingError, check_config, collate, resolve_precision, train,
                                  training_device)

STEPS = ["train.steps=12", "train.checkpoint_every=4", "train.log_every=2", "data.episodes=4", "data.frames=30"]


def run_cli(out: Path, data: Path) -> subprocess.Popen:
    args = ["profile=ci", f"out={out}", f"data_root={data}", *STEPS]
    return subprocess.Popen([sys.executable, "-m", "benchmark.train", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "OMP_WAIT_POLICY": "PASSIVE"})


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, data_root):
    out = tmp_path_factory.mktemp("full")
    assert run_cli(out, data_root).wait() == 0
    return out


def test_killed_run_resumes_to_the_same_loss(tmp_path, data_root, uninterrupted):
    proc = run_cli(tmp_path, data_root)
    deadline = time.time() + 300
    while time.time() < deadline and not (tmp_path / CHECKPOINT).exists():
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = torch.load(tmp_path / CHECKPOINT, weights_only=False)["step"]
    assert first < 12, "the run ended before it was killed"
    assert run_cli(tmp_path, data_root).wait() == 0
    a = json.loads((uninterrupted / "result.json").read_text())
    b = json.loads((tmp_path / "result.json").read_text())
    assert b["steps"] == a["steps"] == 12
    assert abs(a["final_loss"] - b["final_loss"]) < 1e-5
    log = [json.loads(line) for line in (uninterrupted / "metrics.jsonl").read_text().splitlines()]
    assert log[-1]["total"] < log[0]["total"]  # it learns


def test_the_bev_iou_is_recorded_per_class_and_its_mean_is_the_headline(uninterrupted):
    """val_bev_iou_by_class names the BEV classes the held-out frames hold; their mean is val_bev_iou."""
    result = json.loads((uninterrupted / "result.json").read_text())
    by_class = result["val_bev_iou_by_class"]
    assert {"background", "road"} <= by_class.keys() <= set(CLASSES)
    assert all(0 <= v <= 1 for v in by_class.values())
    assert np.mean(list(by_class.values())) == pytest.approx(result["val_bev_iou"], abs=1e-6)


def test_auto_precision_is_bf16_only_where_the_cpu_has_amx():
    """Read against the kernel's CPU flags: bf16 is 8x slower than fp32 for small MILE on an
    AVX2-only CPU and 2x slower with AVX-512 BF16 but no AMX."""
    flags = set(next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags")).split(":")[1].split())
    native = "amx_tile" in flags
    cpu = torch.device("cpu")
    assert resolve_precision("auto", cpu) == ("bf16" if native else "fp32")
    assert [resolve_precision(p, cpu) for p in ("bf16", "fp32")] == ["bf16", "fp32"]
    with pytest.raises(ConfigError, match="train.precision must be one of auto, bf16, fp16, fp32, got 'fp8'"):
        check_config(compose(["profile=ci", "train.precision=fp8"]))


def test_the_paper_profile_trains_on_a_gpu_where_there_is_one(monkeypatch):
    """Without a GPU here: the device and autocast choices a CUDA machine gets (bf16 where the GPU
    has it, else fp16), and CPU batches that stay unpinned."""
    assert training_device() == torch.device("cuda" if torch.cuda.is_available() else "cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert training_device().type == "cuda"
    gpu = torch.device("cuda")
    for supported, precision in ((True, "bf16"), (False, "fp16")):
        monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda s=supported: s)
        assert resolve_precision("auto", gpu) == precision
    batch = collate([{"x": torch.ones(2)}, {"x": torch.zeros(2)}], torch.device("cpu"))
    assert batch["x"].shape == (2, 2) and not batch["x"].is_pinned()


def test_nan_loss_stops_and_keeps_the_checkpoint(tmp_path, data_root, uninterrupted, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    (out / CHECKPOINT).write_bytes((uninterrupted / CHECKPOINT).read_bytes())
    kept = (out / CHECKPOINT).read_bytes()
    cfg = compose(["profile=ci", *STEPS[:-2], "train.steps=20", "data.episodes=4", "data.frames=30"])
    from benchmark.models import mile

    def poisoned(self, batch):
        return {"total": torch.tensor(float("nan")), "action": torch.tensor(float("nan"))}

    monkeypatch.setattr(mile.Mile, "losses", poisoned)
    with pytest.raises(TrainingError, match="non-finite loss at step 12"):
        train(cfg, out, data_root, quiet=True)
    assert (out / CHECKPOINT).read_bytes() == kept


def test_single_frames_first_train_on_as_many_frames_a_step_then_on_windows(tmp_path, data_root, uninterrupted,
                                                                           monkeypatch):
    cfg = compose(["profile=ci", *STEPS[:-2], "train.steps=6", "model.single_frames=0.67", "data.episodes=4",
                   "data.frames=30"])
    from benchmark.models import mile
    shapes, losses = [], mile.Mile.losses

    def recorded(self, batch):
        shapes.append(tuple(batch["image"].shape[:2]))
        return losses(self, batch)

    monkeypatch.setattr(mile.Mile, "losses", recorded)
    train(cfg, tmp_path, data_root, quiet=True)
    B, T = cfg.train.batch_size, cfg.train.sequence_length
    assert T > 1 and shapes == [(B * T, 1)] * 4 + [(B, T)] * 2  # round(0.67 x 6) = 4 steps on single frames
    log = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert [line["step"] for line in log] == [2, 4, 6] and all(np.isfinite(line["total"]) for line in log)


@pytest.mark.parametrize("overrides, message", [
    (["model.single_frames=1"], "model.single_frames: the share of the offline steps on single frames"),
    (["model.single_frames=-0.1"], "at least 0 and below 1, got -0.1"),
    (["model.single_frames=0.5", "train.sequence_length=1"], "every step is on single frames already"),
])
def test_single_frames_out_of_range_fail_naming_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        check_config(compose(["profile=ci", *STEPS, *overrides]))


def test_the_single_frame_model_ignores_single_frames():
    from benchmark.models.registry import build_model
    from benchmark.profiles import profile_from

    cfg = compose(["profile=ci", *STEPS, "model.single_frames=0.5", "model.recurrent=false"])
    check_config(cfg)
    assert build_model(cfg.model, profile_from(cfg).sensors).single_frame_steps(100) == 0
    cfg = compose(["profile=ci", *STEPS, "model.single_frames=0.5"])
    assert build_model(cfg.model, profile_from(cfg).sensors).single_frame_steps(100) == 50


def test_single_frames_that_fill_the_offline_phase_fail_before_any_work(tmp_path, data_root):
    cfg = compose(["profile=ci", *STEPS, "train.steps=4", "model.single_frames=0.9"])  # round(3.6) = all 4
    with pytest.raises(ConfigError, match="4 steps on single frames do not fit in the first phase, offline"):
        train(cfg, tmp_path / "run", data_root, quiet=True)
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("mode", ["reset", "recurrent", "recurrent_noise"])
def test_deployment_modes_drive(uninterrupted, mode):
    model, profile, cfg = load_checkpoint(uninterrupted)
    result = drive_route(lambda slots: MileAgent(model, profile.sensors, mode, sequence_length=4, bev_iou=True,
                                                 slots=slots), "Town02", "WetSunset", 0, 0, profile)
    assert result["inference_hz"] > 0 and 0 <= result["bev_iou"] <= 100
    assert result["steps"] > 0


@pytest.mark.parametrize("mode", ["reset", "recurrent_noise"])
def test_a_route_drives_the_same_alone_and_in_a_batch(uninterrupted, mode):
    """One forward pass for every route of the batch, padded to its size: route 2 starts when
    route 0 or 1 ends, so its slot observes while the other imagines (ratio 0.4)."""
    model, profile, _ = load_checkpoint(uninterrupted)

    def make_agent(slots):
        return MileAgent(model, profile.sensors, mode, 4, imagination_ratio=0.4, slots=slots, bev_iou=True)

    together = drive_routes(make_agent, "Town05", "WetSunset", [0, 1, 2], 0, profile, batch=2)["routes"]
    alone = drive_route(make_agent, "Town05", "WetSunset", 2, 0, profile, batch=2)
    untimed = [{k: v for k, v in r.items() if k not in ("wall_seconds", "inference_hz")} for r in (together[2], alone)]
    assert untimed[0] == untimed[1] and alone["steps"] > 0 and [r["route"] for r in together] == ["r0", "r1", "r2"]


def test_a_mile_video_adds_the_decoded_bev_and_drives_as_without_one(uninterrupted, tmp_path):
    import imageio.v3 as iio

    from benchmark.evaluate.video import PANEL, VideoConfig

    model, profile, _ = load_checkpoint(uninterrupted)

    def make_agent(decode):
        return lambda slots: MileAgent(model, profile.sensors, "recurrent", 4, slots=slots, decode=decode)

    plain = drive_route(make_agent(0), "Town05", "WetSunset", 0, 0, profile)
    filmed = drive_routes(make_agent(2), "Town05", "WetSunset", [0], 0, profile,
                          video=VideoConfig(tmp_path, every=2))["routes"][0]
    frames = iio.imread(filmed["video"], index=None)
    assert frames.shape[0] == (filmed["steps"] + 1) // 2
    h, w = profile.sensors.camera.shape
    panels = round(w * PANEL / h) + 2 * PANEL  # camera, BEV labels, decoded BEV
    assert frames.shape[2] == panels + (-panels) % 16
    assert {k: v for k, v in plain.items() if k not in ("wall_seconds", "inference_hz")} == \
        {k: v for k, v in filmed.items() if k not in ("wall_seconds", "inference_hz", "video")}


def test_reset_equals_recurrent_while_the_buffer_holds_everything(uninterrupted):
    """Before T frames have passed, re-running from a zero state is the recurrent state."""
    import gymnasium as gym
    from benchmark import ENV_ID

    model, profile, _ = load_checkpoint(uninterrupted)
    actions = {}
    for mode in ("reset", "recurrent"):
        env = gym.make(ENV_ID, town="Town01", route=0, seed=0, sensors=profile.sensors, world=profile.world)
        obs, _ = env.reset(seed=0)
        agent = MileAgent(model, profile.sensors, mode, sequence_length=4)
        actions[mode] = []
        for _ in range(4):
            a = agent(obs, env.unwrapped)
            actions[mode].append(a)
            obs, *_ = env.step(a)
    assert np.allclose(actions["reset"], actions["recurrent"], atol=1e-5)


def test_sensitivity_probe_finds_the_camera_in_the_embedding(uninterrupted, capsys):
    from benchmark.diagnostics.sensitivity import main

    assert main(["--checkpoint", str(uninterrupted), "--windows", "8"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:7]}
    assert lines[7].startswith("action L1 after each window's first frame: copying")
    lift = re.search(r"depth entropy ([\d.]+) nats \(uniform ([\d.]+)\)", lines[8])
    assert lines[8].startswith("lifted features mean") and lift, lines[8]
    assert 0 < float(lift.group(1)) <= float(lift.group(2)) + 1e-6  # a distribution's entropy: at most log D
    assert set(rows) == {"image", "route_map", "speed", "executed", "(spread)"}
    assert float(rows["image"][2]) > 0.01  # the encoder reads the camera: blanking it moves x_t
    assert float(rows["executed"][2]) == 0  # the previous actions enter the RSSM, not the embedding
    assert float(rows["executed"][0]) > 0  # ... and move the action through it
    assert all(float(v) >= 0 for v in rows["image"] + rows["route_map"] + rows["speed"])
    channel = re.match(r"stochastic state: posterior sigma ([\d.]+) over a mean that spreads ([\d.]+) between "
                       r"frames; KL to the prior ([\d.]+) nats a frame; BEV IoU decoded from the sample ([\d.]+), "
                       r"from the posterior's mean ([\d.]+)$", lines[9])
    assert channel, lines[9]
    sigma, spread, kl, *ious = map(float, channel.groups())
    assert 0.1 <= sigma <= 2.1 and spread > 0 and kl > 0 and all(0 <= v <= 1 for v in ious)
    assert lines[10].startswith("BEV IoU by frame of the window (vehicle / red light / road; - where absent): ")
    frames = [frame.split(" / ") for frame in lines[10].split(": ", 1)[1].split(", ")]
    assert len(frames) == int(lines[0].split(" of ")[1].split()[0])  # one per frame of the window
    assert all(v == "-" or 0 <= float(v) <= 1 for frame in frames for v in frame)
    assert all(road != "-" for *_, road in frames)  # every frame holds road


def test_light_probe_reads_mile_s_latent_state_at_each_window_s_last_frame(uninterrupted, data_root):
    from benchmark.data.dataset import load_shard
    from benchmark.evaluate.agents import load_checkpoint
    from benchmark.diagnostics.light_probe import mile_readout
    from benchmark.train.loop import sequence_length

    model, _, cfg = load_checkpoint(uninterrupted)
    root = next(p.parent for p in data_root.rglob("manifest.json"))
    name = json.loads((root / "manifest.json").read_text())["shards"][0]
    shard = load_shard(root / name, ("action", "speed"))
    T = sequence_length(cfg)
    frames = [(name, i, i % 2, 5.0) for i in range(len(shard["action"]))]  # (shard, frame, red, metres)
    readout = mile_readout(model, root, frames, T)
    assert list(readout["kept"]) == list(range(T - 1, len(frames)))  # a window needs T frames of its episode
    assert readout["latent"].shape == (len(frames) - T + 1, model.rssm.cfg.hidden + model.rssm.cfg.state)
    assert np.allclose(readout["label"], shard["action"][T - 1:])
    # the policy's own input, captured: the policy on it gives the acceleration read out
    policy_in = torch.from_numpy(readout["policy_in"])
    assert np.allclose(model.policy(policy_in)[:, 0].detach().numpy(), readout["acceleration"], atol=1e-5)
    assert np.allclose(readout["speed"], shard["speed"][T - 1:, 0])
    assert np.all(np.abs(readout["acceleration"]) <= 1)


def test_light_probe_reads_the_light_head_where_the_model_has_one(uninterrupted, data_root):
    from benchmark.config import compose
    from benchmark.diagnostics.light_probe import mile_readout
    from benchmark.models.registry import build_model
    from benchmark.profiles import profile_from

    cfg = compose(["profile=ci", "model.losses.light=1.0"])
    torch.manual_seed(0)
    model = build_model(cfg.model, profile_from(cfg).sensors).eval()
    root = next(p.parent for p in data_root.rglob("manifest.json"))
    name = json.loads((root / "manifest.json").read_text())["shards"][0]
    readout = mile_readout(model, root, [(name, i, 0, 5.0) for i in range(2, 6)], 3)
    head = model.light_head(torch.from_numpy(readout["latent"]))  # the ci latent is the policy's style
    assert readout["light"].shape == (4, 3) and np.allclose(head.detach().numpy(), readout["light"], atol=1e-5)


def test_policy_probe_refits_the_policy_on_the_run_s_frozen_state(uninterrupted, capsys):
    from benchmark.diagnostics.policy_probe import main

    assert main(["--checkpoint", str(uninterrupted), "--every", "1", "--steps", "20"]) == 0
    lines = capsys.readouterr().out.splitlines()
    counts = re.match(r"(\d+) training and (\d+) held-out windows of \d+ frames; held out: (\d+) brake while moving, "
                      r"(\d+) cruise, (\d+) stand$", lines[0])
    assert counts, lines[0]
    train, held, *parts = map(int, counts.groups())
    assert train > 0 and held == sum(parts)
    assert [line[:28].strip() for line in lines[2:5]] == ["the run's own policy", "refit, the run's loss", "refit, brakes x5"]
    for line in lines[2:5]:
        for cell in re.findall(r"(\S+) ([+-][\d.]+)/([+-][\d.]+) +([\d.]+)", line[28:]):
            l1, _, label, share = map(float, cell)
            assert 0 <= l1 <= 2 and -1 <= label <= 1 and 0 <= share <= 1


def test_policy_probe_refit_brakes_where_its_input_says_so():
    """A refit policy weighted 5x learns a rare braking label that one input column carries, which
    the unweighted L1 in as many steps does not reach (its gradient's sign is the cruise's)."""
    from benchmark.diagnostics.policy_probe import fit_policy

    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, 8)).astype(np.float32)
    brake = x[:, 0] > 1.5  # 7 % of the frames
    target = np.stack([np.where(brake, -0.6, 0.3), np.zeros(len(x))], 1).astype(np.float32)
    speed = np.full(len(x), 5.0, np.float32)
    out = {}
    for w in (1.0, 5.0):
        policy = fit_policy(x, target, speed, LossConfig(brake_weight=w), 32, 600, 0)
        with torch.no_grad():
            out[w] = policy(torch.from_numpy(x))[:, 0].numpy()
    assert (out[5.0][brake] < 0).mean() > 0.8 and (out[5.0][~brake] > 0).mean() > 0.9
    assert out[5.0][brake].mean() < out[1.0][brake].mean() - 0.3


def test_linear_probe_separates_what_a_line_separates():
    from benchmark.diagnostics.light_probe import linear_probe

    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 16))
    y = (x[:, 3] - 0.5 * x[:, 7] > 0).astype(int)
    pred = linear_probe(x[:300], y[:300], x[300:])
    assert (pred == y[300:]).mean() > 0.9  # chance: 0.5
