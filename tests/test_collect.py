"""Collection is resumable: a second run does nothing, a SIGKILLed run leaves no half shard and
completes on restart, and every shard loads into the sequence dataset."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from benchmark.config import compose
from benchmark.data.collection import collect
from benchmark.data.dataset import PREVIOUS_ACTION, SequenceDataset, ShardError, load_shard
from benchmark.profiles import get_profile, profile_from

TINY = replace(get_profile("ci").data, episodes=4, frames=25)
RUN = ("import sys; from dataclasses import replace; from benchmark.data.collection import collect; "
       "from benchmark.profiles import get_profile; "
       "collect(replace(get_profile('ci').data, episodes=4, frames=25), sys.argv[1], workers=1, quiet=True)")


def test_kill_and_resume(tmp_path, capsys):
    proc = subprocess.Popen([sys.executable, "-c", RUN, str(tmp_path)], env={**os.environ, "OMP_WAIT_POLICY": "PASSIVE"})
    root = tmp_path / TINY.digest()
    deadline = time.time() + 120
    while time.time() < deadline and not list(root.glob("shard-*")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished_before = len(list(root.glob("shard-*")))
    assert finished_before < TINY.episodes, "the run finished before it could be killed"
    collect(TINY, tmp_path, workers=1, quiet=True)
    manifest = json.loads((root / "manifest.json").read_text())
    assert len(manifest["shards"]) + len(manifest["rejected"]) == TINY.episodes
    assert not list(root.glob(".tmp-*"))
    for shard in manifest["shards"]:
        assert len(load_shard(root / shard, ("image", "action", "bev"))["image"]) == 25
    collect(TINY, tmp_path, workers=1)
    assert "nothing to do" in capsys.readouterr().out
    data = SequenceDataset(root, sequence_length=4)
    item = data[len(data) - 1]
    assert item["image"].shape == (4, 3, 40, 104) and item["action"].shape == (4, 2)


def test_previous_action_is_the_executed_action_one_frame_before(tmp_path):
    """Roach's coach reads the last control: the derived field is `executed` shifted by one frame
    inside an episode, zeros at its first frame."""
    root = collect(replace(TINY, episodes=1), tmp_path, workers=1, quiet=True)
    data = SequenceDataset(root, sequence_length=4, stride=1, fields=("speed", PREVIOUS_ACTION))
    shard = next(root.glob("shard-*"))
    executed = torch.from_numpy(np.load(shard / "executed.npy"))
    assert set(data[0]) == {"speed", "executed", PREVIOUS_ACTION}
    assert torch.equal(data[0][PREVIOUS_ACTION][0], torch.zeros(2)) and torch.equal(data[0][PREVIOUS_ACTION][1:], executed[:3])
    assert torch.equal(data[5][PREVIOUS_ACTION], executed[4:8]) and torch.equal(data[5]["executed"], executed[5:9])
    assert executed.abs().sum() > 0


def test_a_view_hides_the_labels_the_camera_cannot_see(tmp_path):
    """With a view (MILE's model.mask_view), the BEV labels outside it read as background and their
    instance targets as 0; inside it, and every other field, are as collected."""
    root = collect(replace(TINY, episodes=1), tmp_path, workers=1, quiet=True)
    fields = ("bev", "centre", "offset", "speed")
    plain = SequenceDataset(root, sequence_length=4, fields=fields)
    size = plain[0]["bev"].shape[-1]
    view = np.zeros((size, size), bool)
    view[: size // 2, :] = True  # the far half
    masked = SequenceDataset(root, sequence_length=4, fields=fields, view=view)
    labelled = [i for i in range(len(plain)) if plain[i]["bev"][:, ~view].any()]
    assert labelled, "the episode has no labels outside the view to hide"
    for i in labelled[:3]:
        a, b = plain[i], masked[i]
        assert not b["bev"][:, ~view].any() and not b["centre"][:, ~view].any() and not b["offset"][:, :, ~view].any()
        assert torch.equal(a["bev"][:, view], b["bev"][:, view]) and torch.equal(a["offset"][:, :, view], b["offset"][:, :, view])
        assert torch.equal(a["speed"], b["speed"])


def test_held_shards_label_braking_at_standstill_as_a_hold(tmp_path):
    """On-policy rounds' labels (`on_policy.standstill_hold`): where the ego stands, a braking
    label becomes 0; where it moves, or the label accelerates, or the shard is not held, the label
    stays the expert's, steering included."""
    root = collect(replace(TINY, episodes=1), tmp_path, workers=1, quiet=True)
    shard = next(root.glob("shard-*"))
    speed = np.load(shard / "speed.npy")
    speed[:, 0] = [0.0, 0.05, 3.0, 0.0] * 6 + [0.0]
    np.save(shard / "speed.npy", speed)
    action = np.load(shard / "action.npy")
    action[:, 0] = [-0.9, -0.2, -0.5, 0.3] * 6 + [-1.0]
    np.save(shard / "action.npy", action)
    held = SequenceDataset(root, sequence_length=4, fields=("speed", "action"), shards=[shard.name], held=[shard.name])
    plain = SequenceDataset(root, sequence_length=4, fields=("speed", "action"), shards=[shard.name])
    assert torch.equal(held[0]["action"][:, 0], torch.tensor([0.0, 0.0, -0.5, 0.3]))
    assert torch.equal(held[0]["action"][:, 1], plain[0]["action"][:, 1])
    assert torch.equal(plain[0]["action"], torch.from_numpy(action[:4]))
    with pytest.raises(ValueError, match="action and speed"):
        SequenceDataset(root, sequence_length=4, fields=("action",), shards=[shard.name], held=[shard.name])


def test_truncated_shard_is_named(tmp_path):
    root = collect(replace(TINY, episodes=1), tmp_path, workers=1, quiet=True)
    shard = next(root.glob("shard-*"))
    data = (shard / "action.npy").read_bytes()
    (shard / "action.npy").write_bytes(data[: len(data) // 2])
    with pytest.raises(ShardError, match=str(shard.name)):
        SequenceDataset(root, sequence_length=4)


def test_perturbations_are_executed_and_not_labelled_and_the_committed_records_name_this_data(tmp_path):
    """Acceleration pulses change what is driven (the speeds) and what is executed, never the
    label beyond the expert's reaction; without pulses the executed command is the label plus the
    steering pulses only. The committed ci records name the data sets this code collects: the ci
    profile's, and each other one (a resolution's camera) by the digest its own config gives now."""
    committed = {p.name: json.loads(p.read_text())
                 for p in Path(__file__).parent.parent.glob("results/*/ci/collect-*.json")}
    assert f"collect-{get_profile('ci').data.digest()}.json" in committed
    for name, record in committed.items():
        assert name == f"collect-{profile_from(OmegaConf.create(record['payload']['config'])).data.digest()}.json"
    assert replace(TINY, expert_stop_headway=0.6).digest() != TINY.digest()
    noisy = replace(TINY, episodes=1, throttle_noise=1.0)
    assert noisy.digest() != TINY.digest()
    runs = []
    for cfg in (replace(TINY, episodes=1), noisy):
        root = collect(cfg, tmp_path, workers=1, quiet=True)
        runs.append({k: np.load(next(root.glob("shard-*")) / f"{k}.npy") for k in ("speed", "action", "executed")})
    assert np.abs(runs[0]["speed"] - runs[1]["speed"]).max() > 0.3
    assert np.array_equal(runs[0]["executed"][:, 0], runs[0]["action"][:, 0])
    assert np.abs(runs[1]["executed"][:, 0] - runs[1]["action"][:, 0]).max() > 0.1


def test_labels_counts_braking_and_going_at_standstill(tmp_path, capsys):
    from benchmark.diagnostics import labels

    for r, (speed, accel) in enumerate([([0.0, 0.05, 0.0, 3.0], [-1.0, -0.5, 0.4, -2.0]),
                                        ([0.0, 0.0], [0.2, 0.0])], start=1):
        shard = tmp_path / f"on-policy-{r}" / "key" / "shard-00000"
        shard.mkdir(parents=True)
        np.save(shard / "speed.npy", np.array(speed, np.float32)[:, None])
        np.save(shard / "action.npy", np.stack([accel, np.zeros(len(accel))], 1).astype(np.float32))
        (shard / "episode.json").write_text(json.dumps({"frames": len(speed)}))
        (shard.parent / "manifest.json").write_text(json.dumps({"shards": ["shard-00000"]}))
    (tmp_path / "on-policy-10").mkdir()  # no manifest: not a data set
    sets = labels.data_sets(tmp_path)
    assert [p.parent.name for p in sets] == ["on-policy-1", "on-policy-2"]
    first = labels.standing_labels(sets[0])
    assert first == {"frames": 4, "standing": 3, "brake": 2, "brake_mean": -0.75, "go": 1}
    assert labels.standing_labels(sets[1])["brake"] == 0
    assert labels.main([str(tmp_path / "nothing")]) == 2 and "neither a data set" in capsys.readouterr().err


def test_bev_classes_counts_each_class_s_pixels_and_frames(tmp_path, capsys):
    from benchmark.diagnostics import bev_classes
    from benchmark.sensors.bev import CLASSES

    shard = tmp_path / "data" / "shard-00000"
    shard.mkdir(parents=True)
    bev = np.zeros((2, 4, 4), np.uint8)  # background, but: 6 road pixels over both frames, 2 red-light ones in one
    bev[:, 0, :3] = CLASSES.index("road")
    bev[1, 3, :2] = CLASSES.index("red_light")
    np.save(shard / "bev.npy", bev)
    (shard / "episode.json").write_text(json.dumps({"frames": 2}))
    (shard.parent / "manifest.json").write_text(json.dumps({"shards": ["shard-00000"]}))
    # a 4 x 4 grid of 1 m cells: column centres 1.5, 0.5, 0.5 and 1.5 m beside the ego's axis, all within 2 m
    bev_config = {"size": 4, "resolution": 1.0, "behind": 1.0}
    (shard.parent / "config.json").write_text(json.dumps({"config": {"sensors": {"bev": bev_config}}}))
    counts = bev_classes.class_counts(shard.parent)
    red, road = CLASSES.index("red_light"), CLASSES.index("road")
    assert int(counts["total"]) == 2 and counts["pixels"].sum() == 32
    assert (counts["pixels"][road], counts["frames"][road]) == (6, 2)
    assert (counts["pixels"][red], counts["frames"][red]) == (2, 1)
    assert counts["lateral"][red] == 2.0 and counts["lateral"][road] == 2 * (1.5 + 0.5 + 0.5)
    assert bev_classes.main([str(shard.parent)]) == 0
    red_line = next(line for line in capsys.readouterr().out.splitlines() if "red_light" in line)
    assert red_line.split()[1:] == ["6.250", "50.0", "2.0", "1.0", "100.0"]


def test_bev_classes_in_view_counts_only_the_cells_the_camera_sees(tmp_path):
    """At small, a frame of road everywhere: in view, the class's pixels are the camera's cells."""
    from benchmark.diagnostics import bev_classes
    from benchmark.sensors.bev import camera_view

    sensors = profile_from(compose(["profile=small"])).sensors
    shard = tmp_path / "shard-00000"
    shard.mkdir()
    np.save(shard / "bev.npy", np.ones((1, sensors.bev.size, sensors.bev.size), np.uint8))
    (shard / "episode.json").write_text(json.dumps({"frames": 1}))
    (tmp_path / "manifest.json").write_text(json.dumps({"shards": ["shard-00000"]}))
    (tmp_path / "config.json").write_text(json.dumps({"config": {"sensors": {
        "bev": dataclasses.asdict(sensors.bev), "camera": dataclasses.asdict(sensors.camera)}}}))
    seen = camera_view(sensors.bev, sensors.camera).sum()
    assert 0 < seen < sensors.bev.size ** 2
    assert bev_classes.class_counts(tmp_path, view=True)["pixels"][1] == seen
    assert bev_classes.class_counts(tmp_path)["pixels"][1] == sensors.bev.size ** 2


def test_the_pulses_peak_scales_every_pulse():
    """`throttle_noise_peak` (DataConfig) is the pulses' amplitude: the same draws at half the peak
    give half of every perturbation."""
    from benchmark.data.collection import PulseNoise

    full, half = (PulseNoise(0.5, peak, np.random.default_rng(4)) for peak in (0.4, 0.2))
    values = np.array([[full(), half()] for _ in range(200)])
    assert np.abs(values[:, 0]).max() > 0.1 and np.abs(values[:, 0]).max() <= 0.4
    assert np.allclose(values[:, 1], values[:, 0] / 2)
    assert replace(TINY, throttle_noise_peak=0.2).digest() != TINY.digest()
    assert replace(TINY, expert_stop_braking=3.0).digest() != TINY.digest()
