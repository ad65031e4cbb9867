"""The baselines of Table 1 for real on the ci profile: the PID follows waypoints in the world,
the waypoint and track targets derived from the shards match the simulator's true poses, and
each baseline builds, trains through the one training loop and drives a route."""

import json
import os
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from benchmark import ENV_ID
from benchmark.config import compose
from benchmark.data.collection import PulseNoise, collect, collect_episodes
from benchmark.evaluate.agents import load_checkpoint
from benchmark.evaluate.baseline_agents import BaselineAgent, Creep, CreepConfig
from benchmark.evaluate.closed_loop import drive_route, drive_routes
from benchmark.evaluate.pid import PidConfig, WaypointController
from benchmark.evaluate.student import student_driver
from benchmark.models.baselines import roach_ppo, targets
from benchmark.models.baselines.roach import Heads, mean_action
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.models.registry import BASELINES, build_model, model_config
from benchmark.profiles import get_profile, profile_from
from benchmark.sensors.frames import to_pixels, world_to_ego
from benchmark.sim.expert import Expert, from_action
from benchmark.specs.plan import expand
from benchmark.specs.schema import load_spec
from benchmark.train.loop import CHECKPOINT, TrainingError, on_policy_data, seed_everything, train

SPECS = Path(__file__).parent.parent / "ablations"
STEPS = ["train.steps=2", "train.checkpoint_every=2", "train.log_every=1", "data.episodes=4", "data.frames=30"]


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


def empty_world(town: str = "Town01", route: int = 0):
    """The ci world without traffic: the ego and the town's lanes."""
    profile = get_profile("ci")
    env = gym.make(ENV_ID, town=town, route=route, seed=0, world=replace(profile.world, traffic_scale=0.0))
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("radius", [None, 20.0])
def test_pid_tracks_a_straight_and_a_curved_path(radius):
    """A path from the ego's start (a line, or a left arc of 20 m radius) fed as waypoints 0.4 s
    apart at 5 m/s: the car stays within centimetres of it and holds the speed."""
    env = empty_world()
    world = env.unwrapped.world
    ego = world.ego
    s = np.arange(0.0, 200.0, 0.25)
    local = np.stack([s, 0 * s], 1) if radius is None else \
        np.stack([radius * np.sin(s / radius), radius * (1 - np.cos(s / radius))], 1)
    c, sn = np.cos(ego.heading), np.sin(ego.heading)
    path = ego.position + local @ np.array([[c, sn], [-sn, c]])
    controller = WaypointController(PidConfig(), interval=0.4, dt=0.2)
    errors, speeds = [], []
    for _ in range(60):
        i = int(np.argmin(np.linalg.norm(path - ego.position, axis=1)))
        errors.append(np.linalg.norm(path[i] - ego.position))
        speeds.append(ego.speed)
        ahead = np.minimum(i + np.arange(1, 5) * 8, len(path) - 1)  # 2 m apart: 5 m/s x 0.4 s
        world.step(*from_action(controller(world_to_ego(path[ahead], ego.position, ego.heading), ego.speed)))
    settled = slice(25, None)
    assert max(errors[settled]) < 0.2
    assert np.abs(np.array(speeds[settled]) - 5.0).max() < 0.25
    turned = (ego.heading - np.arctan2(sn, c) + np.pi) % (2 * np.pi) - np.pi
    assert (abs(turned) < 0.02) if radius is None else (turned > 0.5)  # the arc turns left


def test_pid_stops_on_waypoints_bunched_at_the_ego():
    env = empty_world()
    world = env.unwrapped.world
    controller = WaypointController(PidConfig(), interval=0.4, dt=0.2)
    ahead = np.array([[2.0, 0.0], [4.0, 0.0], [6.0, 0.0], [8.0, 0.0]])
    for _ in range(15):
        world.step(*from_action(controller(ahead, world.ego.speed)))
    assert world.ego.speed > 3.0
    for _ in range(15):
        action = controller(np.zeros((4, 2)), world.ego.speed)
        world.step(*from_action(action))
    assert action[0] < 0 and world.ego.speed < 0.05


def test_lbc_reads_its_desired_speed_from_all_waypoints():
    """A start from a standstill at 2 m/s^2 (waypoints 0.4 s apart): the first two intervals ask
    for 0.8 m/s, all five for 2.0 m/s, as LBC's released agent reads them; LBC's agent does so."""
    ahead = np.stack([0.5 * 2.0 * (0.4 * np.arange(1, 6)) ** 2, np.zeros(5)], 1)
    first = WaypointController(PidConfig(), interval=0.4, dt=0.2)
    every = WaypointController(PidConfig(speed_intervals=None), interval=0.4, dt=0.2)
    assert first.desired_speed(ahead) == pytest.approx(0.8)
    assert every.desired_speed(ahead) == pytest.approx(2.0)
    profile = get_profile("ci")
    for name, intervals in (("lbc", None), ("transfuser", 2)):
        model = build_model(compose(["profile=ci", f"model={name}"]).model, profile.sensors)
        assert BaselineAgent(model, profile.sensors, profile.world.policy_hz).pid.speed_intervals == intervals


def expert_drive(town: str, seed: int, ticks: int) -> dict:
    """The fields a shard stores, and the true poses and car positions, of an expert drive with
    the collection's steering perturbations (profile small: 60 m of simulated traffic)."""
    profile = get_profile("small")
    env = gym.make(ENV_ID, town=town, route="random", seed=seed, world=profile.world, route_length=600.0)
    obs, _ = env.reset(seed=seed)
    expert, noise = Expert(), PulseNoise(0.2, 0.1, np.random.default_rng(seed))
    out = {"route": [], "speed": [], "vehicles": [], "pose": [], "ids": [], "cars": []}
    for _ in range(ticks):
        world = env.unwrapped.world
        for k in ("route", "speed", "vehicles"):
            out[k].append(obs[k])
        out["pose"].append([*world.ego.position, world.ego.heading])
        order = np.argsort([np.linalg.norm(car.position - world.ego.position) for car in world.cars])[:8]
        out["ids"].append([world.cars[i].id for i in order])  # the rows of `vehicles`, as the env sorts them
        out["cars"].append({car.id: car.position.copy() for car in world.cars})
        obs, *_ = env.step(np.clip(expert(world) + [0.0, noise()], -1, 1))
    return out


def in_pose(point: np.ndarray, pose) -> np.ndarray:
    return world_to_ego(point, np.asarray(pose[:2]), pose[2])


@pytest.fixture(scope="module")
def drives():
    return [expert_drive(town, seed, 90) for town, seed in (("Town03", 2), ("Town06", 4))]


def test_creep_starts_a_stuck_car_only_onto_a_free_road():
    """TransFuser's stuck detector: after stuck_seconds standing, `seconds` of creep throttle,
    unless lidar points above the ground lie just ahead; a moving car never creeps."""
    lidar = get_profile("ci").sensors.lidar
    cfg = CreepConfig(stuck_seconds=2.0, seconds=1.0)
    free = np.zeros((2, lidar.size, lidar.size), np.uint8)
    blocked = free.copy()
    col, row = np.floor(to_pixels(np.array([4.0, 0.0]), lidar.size, lidar.resolution, lidar.behind)).astype(int)
    blocked[1, row, col] = 3  # a car 4 m ahead of the ego's centre
    for grid, speed, creeps in ((free, 0.0, True), (blocked, 0.0, False), (free, 5.0, False)):
        creep = Creep(cfg, lidar, policy_hz=5)
        raised = [creep(-0.5, speed, grid) == cfg.throttle for _ in range(20)]
        assert sum(raised) == (5 if creeps else 0)
        if creeps:
            assert raised.index(True) == 10  # after 2 s at 5 Hz


def test_waypoints_derived_from_the_shard_fields_match_the_true_poses(drives):
    errors = []
    for d in drives:
        batch = {k: torch.tensor(np.array(d[k]))[None] for k in ("route", "speed")}
        F = len(d["pose"]) - 10
        derived = targets.future_poses(batch["route"], batch["speed"], F, 5, 2)[0].numpy()  # (F, 5, 3)
        for f in range(F):
            for k in range(5):
                errors.append(np.linalg.norm(derived[f, k, :2] - in_pose(np.array(d["pose"][f + 2 * k + 2][:2]),
                                                                         d["pose"][f])))
    errors = np.array(errors).reshape(-1, 5)
    assert errors[:, -1].mean() < 0.15 and np.percentile(errors[:, -1], 95) < 0.6  # after 2 s (about 10 m)
    assert errors[:, 0].mean() < 0.05


def test_other_vehicles_tracked_from_the_shard_fields_match_their_true_paths(drives):
    errors, tracked, total = [], 0, 0
    for d in drives:
        batch = {k: torch.tensor(np.array(d[k]))[None] for k in ("route", "speed", "vehicles")}
        F = len(d["pose"]) - 10
        now, futures, valid = targets.vehicle_futures(batch, F, 5, 2)
        for f in range(F):
            for n, ident in enumerate(d["ids"][f]):
                for k in range(5):
                    later = d["cars"][f + 2 * k + 2]
                    total += 1
                    if not valid[f, n, k]:
                        continue
                    assert ident in later, "a track outlived its car"
                    tracked += 1
                    errors.append(np.linalg.norm(futures[f, n, k].numpy() - in_pose(later[ident], d["pose"][f])))
    errors = np.array(errors)
    assert tracked > 0.8 * total
    assert errors.mean() < 0.2 and (errors > 1.0).mean() < 0.05


def train_baseline(name: str, out, data_root, *overrides: str) -> dict:
    cfg = compose(["profile=ci", f"model={name}", f"out={out}", *STEPS, *overrides])
    return train(cfg, out, data_root, quiet=True)


@pytest.mark.parametrize("name", list(BASELINES))
def test_each_baseline_builds_trains_and_drives_a_route(name, data_root, tmp_path):
    result = train_baseline(name, tmp_path, data_root)
    assert result["steps"] == 2 and np.isfinite(result["final_loss"]) and (tmp_path / CHECKPOINT).exists()
    assert any(k.startswith("val_") for k in result)
    model, profile, cfg = load_checkpoint(tmp_path)
    assert cfg.model.name == name
    def make_agent(slots):
        return BaselineAgent(model, profile.sensors, profile.world.policy_hz, slots=slots)

    both = drive_routes(make_agent, "Town05", "CloudyNoon", [0, 1], 0, profile, batch=2)["routes"]
    route = drive_route(make_agent, "Town05", "CloudyNoon", 0, 0, profile, batch=2)
    assert route["steps"] > 0 and 0 <= route["driving_score"] <= 100 and route["inference_hz"] > 0
    assert untimed(route) == untimed(both[0])  # a route's record does not depend on the routes beside it


def untimed(route: dict) -> dict:
    return {k: v for k, v in route.items() if k not in ("wall_seconds", "inference_hz")}


@pytest.mark.parametrize("name", ["lbc", "roach", "mile"])
def test_an_on_policy_round_lets_the_student_drive_and_trains_it_on_what_the_expert_labels(name, data_root, tmp_path,
                                                                                         monkeypatch):
    """DAgger (LBC's on-policy stage, Roach's rounds; MILE's off-paper option): after the offline
    phases the run's own student drives fresh episodes (its commands recorded as executed) with the
    expert labelling, and trains on them as well; a run resumed at its end collects nothing again
    and reports the same. Paths relative to the working directory, as the runner's default cache."""
    monkeypatch.chdir(tmp_path)
    data_root, tmp_path = Path(os.path.relpath(data_root, tmp_path)), Path(".")
    out = tmp_path / "run"
    cfg = compose(["profile=ci", f"model={name}", f"out={out}", *STEPS, "+model.on_policy.rounds=1",
                   "+model.on_policy.episodes=1", "+model.on_policy.steps=2"])
    with pytest.raises(TrainingError, match="needs a driver"):
        train(cfg, tmp_path / "no-driver", data_root, quiet=True)
    result = train(cfg, out, data_root, quiet=True, make_driver=student_driver)
    assert result["steps"] == 4 and len(result["on_policy_frames"]) == 1 and result["on_policy_frames"][0] >= 12
    episodes = on_policy_data(profile_from(cfg).data, model_config(cfg.model)[1].on_policy, 1)
    shard = out / "on-policy-1" / episodes.digest() / "shard-00000"
    student = np.load(shard / "speed.npy")
    expert = np.load(collect(episodes, tmp_path / "expert", workers=1, quiet=True) / "shard-00000" / "speed.npy")
    assert np.abs(student[:len(expert)] - expert[:len(student)]).max() > 0.5, "the student did not drive the round"
    executed, labels = np.load(shard / "executed.npy"), np.load(shard / "action.npy")
    assert np.abs(executed - labels).max() > 0.1, "the round recorded the expert's labels as what was executed"
    assert train(cfg, out, data_root, quiet=True, make_driver=student_driver) == result


@pytest.mark.parametrize("name", ["lbc", "mile"])
def test_an_episode_driven_beside_others_records_what_it_records_alone(name, data_root, tmp_path):
    """model.on_policy.batch: the student drives a round's episodes side by side, one forward pass
    per tick; each episode's shard is the one it gets in a batch of its own (idle slots padded)."""
    run = tmp_path / "run"
    train(compose(["profile=ci", f"model={name}", *STEPS]), run, data_root, quiet=True)
    episodes = replace(on_policy_data(get_profile("ci").data, OnPolicyConfig(), 1), episodes=3, frames=12)
    together = collect(episodes, tmp_path / "together", workers=1, quiet=True, make_driver=student_driver(run),
                       slots=3)
    alone = tmp_path / "alone" / episodes.digest()
    alone.mkdir(parents=True)
    collect_episodes(episodes, [2], alone, student_driver(run), slots=3)
    for key in ("image", "speed", "action", "executed"):
        first, second = (np.load(root / "shard-00002" / f"{key}.npy") for root in (together, alone))
        np.testing.assert_array_equal(first, second, err_msg=key)
    images = [np.load(together / f"shard-{i:05d}" / "image.npy") for i in (0, 2)]
    assert not np.array_equal(images[0][:2], images[1][:2]), "the slots drove the same episode"


def test_a_finished_run_given_a_round_goes_on_as_the_run_planned_with_it(data_root, tmp_path, monkeypatch):
    """More on-policy rounds for a finished run (resumed with them): it switches to the round's own
    OneCycle where the planned run does, and ends with the planned run's loss."""
    monkeypatch.chdir(tmp_path)
    data_root = Path(os.path.relpath(data_root, tmp_path))
    mile = ["profile=ci", "model=mile", *STEPS]
    one_round = ["+model.on_policy.rounds=1", "+model.on_policy.episodes=1", "+model.on_policy.steps=2"]
    planned = train(compose([*mile, *one_round]), Path("planned"), data_root, quiet=True, make_driver=student_driver)
    offline = train(compose(mile), Path("extended"), data_root, quiet=True)
    extended = train(compose([*mile, *one_round]), Path("extended"), data_root, quiet=True, make_driver=student_driver)
    assert offline["steps"] == 2 and extended["steps"] == planned["steps"] == 4
    assert extended["on_policy_frames"] == planned["on_policy_frames"]
    assert extended["final_loss"] == pytest.approx(planned["final_loss"], abs=1e-5)


def test_gae_is_the_discounted_sum_of_td_errors_within_each_episode():
    rng = np.random.default_rng(0)
    n, gamma, lam = 9, 0.9, 0.8
    rewards, values, next_values = (torch.tensor(rng.normal(size=n), dtype=torch.float32) for _ in range(3))
    ends = torch.tensor([0, 0, 1, 0, 0, 0, 1, 0, 1], dtype=torch.float32)  # three episodes
    advantages, returns = roach_ppo.gae(rewards, values, next_values, ends, gamma, lam)
    delta = rewards + gamma * next_values - values  # next_values: the value of each transition's next state
    for t in range(n):
        end = t + int(np.argmax(ends[t:].numpy() > 0))
        expected = sum((gamma * lam) ** (k - t) * delta[k] for k in range(t, end + 1))
        assert advantages[t] == pytest.approx(float(expected), abs=1e-5)
    assert torch.allclose(returns, advantages + values)


PPO = "+model.ppo={iterations: 2, rollout_steps: 40, batch_size: 16, epochs: 2}"


def test_the_roach_coach_fine_tunes_with_ppo_before_its_student(data_root, tmp_path):
    """The coach drives (its own Beta samples, no camera), PPO moves its weights, then the student
    learns from it; iterations resume whole: one more after a first equals two from the start."""
    result = train_baseline("roach", tmp_path / "ppo", data_root, PPO)
    assert len(result["coach_ppo"]["mean_return"]) == 2 and result["steps"] == 2
    lines = [json.loads(line) for line in (tmp_path / "ppo" / "ppo.jsonl").read_text().splitlines()]
    assert all(line["transitions"] >= 40 and np.isfinite(line["surrogate"]) for line in lines)
    train_baseline("roach", tmp_path / "offline", data_root)
    tuned, offline = (torch.load(tmp_path / d / CHECKPOINT, weights_only=False)["model"] for d in ("ppo", "offline"))
    assert any(not torch.equal(tuned[k], offline[k]) for k in tuned if k.startswith("coach."))

    cfg = compose(["profile=ci", "model=roach", *STEPS, PPO])
    model = build_model(cfg.model, get_profile("ci").sensors)
    data = profile_from(cfg).data
    start = {k: v.clone() for k, v in model.coach.state_dict().items()}
    (tmp_path / "whole").mkdir()
    torch.manual_seed(0)
    roach_ppo.fine_tune(model, data, tmp_path / "whole", quiet=True)
    whole = {k: v.clone() for k, v in model.coach.state_dict().items()}
    model.coach.load_state_dict(start)
    (tmp_path / "killed").mkdir()
    torch.manual_seed(0)
    model.ppo = replace(model.ppo, iterations=1)
    roach_ppo.fine_tune(model, data, tmp_path / "killed", quiet=True)  # a run killed after its first iteration
    model.coach.load_state_dict(start)  # the process dies: what is left is ppo.pt
    model.ppo = replace(model.ppo, iterations=2)
    roach_ppo.fine_tune(model, data, tmp_path / "killed", quiet=True)
    assert all(torch.equal(whole[k], v) for k, v in model.coach.state_dict().items())


def test_roach_declares_its_coach_s_ppo_as_a_phase_between_the_coach_s_and_the_agent_s():
    """The phases a training runs, by name: the coach's PPO takes none of the loop's steps, the
    on-policy rounds follow the offline steps."""
    cfg = compose(["profile=ci", "model=roach", PPO, "+model.on_policy.rounds=2", "+model.on_policy.steps=3"])
    phases = build_model(cfg.model, get_profile("ci").sensors).phases(10)
    assert [(p.name, p.kind, p.begin, p.end, p.round) for p in phases] == [
        ("teacher", "offline", 0, 5, 0), ("coach_ppo", "reinforcement", 5, 5, 0), ("student", "offline", 5, 10, 0),
        ("on_policy_1", "on_policy", 10, 13, 1), ("on_policy_2", "on_policy", 13, 16, 2)]


@pytest.mark.parametrize("name, teacher", [("lbc", "teacher"), ("roach", "coach")])
def test_the_teacher_learns_first_then_only_the_student(name, teacher, data_root, tmp_path):
    """With the whole run given to the teacher only its weights move; with none, only the student's."""
    for share, learner in ((1.0, teacher), (0.0, "student")):
        out = tmp_path / f"share{share}"
        train_baseline(name, out, data_root, f"model.teacher_share={share}")
        trained = torch.load(out / CHECKPOINT, weights_only=False)["model"]
        cfg = compose(["profile=ci", f"model={name}"])
        seed_everything(0)  # as train() does before it builds the model
        initial = build_model(cfg.model, get_profile("ci").sensors).state_dict()
        moved = {part: any(not torch.equal(trained[k], initial[k]) for k in trained if k.startswith(part + "."))
                 for part in (teacher, "student")}
        assert moved == {teacher: learner == teacher, "student": learner == "student"}


def test_roach_beta_heads_stay_unimodal_and_bounded():
    """However large the latent, alpha and beta stay in (1, max_concentration): the coach's
    likelihood cannot sharpen without bound and has to move the mean."""
    heads = Heads(8, 50.0)
    j = torch.randn(64, 8) * torch.logspace(-2, 4, 64)[:, None]
    concentration, value = heads(j)
    assert concentration.shape == (64, 2, 2) and value.shape == (64,)
    assert concentration.min() >= 1.0 and concentration.max() <= 50.0
    assert concentration.max() > 40.0 and mean_action(concentration).abs().max() < 1.0


def test_the_specs_with_baselines_expand_and_mile_keeps_its_committed_hashes():
    """Tables 1 and 6-8 expand to every variant; the baselines' sizes left MILE's resolved configs
    as they were, so the committed Table 2 and Figure 3 records still name the same train units."""
    for name in ("baselines", "train_town", "transfuser_setting", "lav_setting"):
        spec = load_spec(SPECS / f"{name}.yaml")
        assert {u.payload["variant"] for u in expand(spec, "ci", (0,)).units["train"]} == {v.name for v in spec.learned}
    for name in ("components", "latent_dim"):
        committed = {json.loads(p.read_text())["hash"] for p in (SPECS.parent / "results" / name / "ci").glob("train-*.json")}
        assert committed and {u.key for u in expand(load_spec(SPECS / f"{name}.yaml"), "ci").units["train"]} == committed


def test_the_teacher_and_the_student_each_get_a_whole_learning_rate_cycle(data_root, tmp_path):
    """One OneCycle schedule per phase: the teacher's learning rate anneals before the student's
    warms up again (in one long cycle the teacher would see only the warm-up)."""
    cfg = compose(["profile=ci", "model=lbc", f"out={tmp_path}", *STEPS[2:], "train.steps=12",
                   "train.checkpoint_every=12", "model.teacher_share=0.5"])
    train(cfg, tmp_path, data_root, quiet=True)
    lr = [json.loads(line)["lr"] for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    teacher, student = lr[:5], lr[5:11]  # the rates of updates 2-6 and 7-12 (logged after each step)
    assert max(teacher) > 10 * teacher[-1], "the teacher's learning rate did not anneal"
    assert max(student) > 10 * student[0] and max(student) > 10 * student[-1]
