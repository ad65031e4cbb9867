"""python -m benchmark.params --profile paper: the paper's Table 9 (parameters per component)
and Table 10 (hyperparameters), from the live config."""

from __future__ import annotations

import argparse
import sys

from benchmark.config import ConfigError, compose
from benchmark.models.registry import build_model
from benchmark.profiles import profile_from
from benchmark.cli import add_profile

# Paper Table 9, millions of parameters.
PAPER_TABLE_9 = {"encoder": 34.9, "posterior": 3.9, "prior": 2.1, "gru_cell": 6.9, "bev_decoder": 34.2, "policy": 5.9}


def component_counts(model) -> dict[str, float]:
    """Millions of parameters per component, grouped as the paper's Table 9 (the action embedding is
    shared by prior and posterior and counted with neither, the GRU cell includes its input layer)."""
    def count(*modules) -> float:
        return sum(p.numel() for m in modules for p in m.parameters()) / 1e6

    return {"encoder": count(model.encoder), "posterior": count(model.rssm.posterior), "prior": count(model.rssm.prior),
            "gru_cell": count(model.rssm.gru, model.rssm.pre_gru), "bev_decoder": count(model.bev_decoder),
            "policy": count(model.policy)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.params", description=__doc__.splitlines()[0])
    add_profile(ap, "paper")
    ap.add_argument("overrides", nargs="*", help="hydra overrides, e.g. model.rssm.hidden=512")
    args = ap.parse_args(argv)
    try:
        cfg = compose([f"profile={args.profile}", *args.overrides])
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    profile = profile_from(cfg)
    model = build_model(cfg.model, profile.sensors)
    counts = component_counts(model)
    print(f"Table 9: parameters per component (millions), profile {args.profile}")
    print(f"{'component':>12} {'ours':>8} {'paper':>8} {'ratio':>7}")
    for name, ours in counts.items():
        paper = PAPER_TABLE_9[name]
        print(f"{name:>12} {ours:8.2f} {paper:8.1f} {ours / paper:7.2f}")
    total = sum(p.numel() for p in model.parameters()) / 1e6
    print(f"{'total':>12} {total:8.2f}")
    m, t, s = cfg.model, cfg.train, profile.sensors
    print("\nTable 10: hyperparameters")
    rows = [("image", f"{s.camera.height}x{s.camera.width} cropped to {s.camera.shape[0]}x{s.camera.shape[1]}"),
            ("field of view", f"{s.camera.fov} deg"), ("camera position", str(list(s.camera.position))),
            ("BEV labels", f"{s.bev.size}x{s.bev.size} at {s.bev.resolution} m"),
            ("lifting grid", f"{m.lift.grid}x{m.lift.grid} at {m.lift.resolution} m, depth {m.lift.depth_min}-"
                             f"{m.lift.depth_max} m in {m.lift.depth_bins} bins, top {m.lift.top_k}"),
            ("embedding x_t", m.encoder.embedding), ("h (GRU)", m.rssm.hidden), ("s (Gaussian)", m.rssm.state),
            ("action embedding", m.rssm.action_embedding), ("observation dropout", m.rssm.observation_dropout),
            ("KL weight / balancing", f"{m.losses.kl} / {m.losses.kl_balancing}"),
            ("segmentation weight / top-k", f"{m.losses.segmentation} / {m.losses.segmentation_top_k}"),
            ("instance centre / offset weights", f"{m.losses.centre} / {m.losses.offset}"),
            ("optimiser", f"AdamW lr {t.lr}, weight decay {t.weight_decay} (not on biases and norms)"),
            ("schedule", f"OneCycleLR, pct_start {t.pct_start}"), ("batch size", t.batch_size),
            ("sequence length", f"{t.sequence_length} frames at {profile.world.policy_hz} Hz"),
            ("iterations", t.steps), ("precision", t.precision), ("gradient clipping", t.grad_clip)]
    for key, value in rows:
        print(f"  {key:<34} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
