"""Where a training iteration's time goes: forward and backward time and FLOPs of each part of a
model, the rest of the forward pass (losses, glue), the optimiser step and data loading, and the
FLOP rate achieved against a large matmul's in the same process (`python -m benchmark.bench train
--breakdown`).

Times come from two measurements. Plain iterations, timed with `perf_counter` around the
forward pass, the backward pass and the optimiser step, give the totals. One iteration under
`torch.profiler` gives each part's share: its forward ops are the ones run inside the part's
`forward`, and its backward ops are the autograd nodes those ops created (matched by the
profiler's sequence numbers). Shares of the profiled pass are scaled to the plain one, so the
profiler's own overhead stays out of the figures. FLOPs are counted by
`torch.utils.flop_counter`'s formulas (convolutions, matmuls and attention; elementwise ops
count 0), attributed to parts in the same way."""

from __future__ import annotations

import bisect
import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import torch
from torch import nn
from torch.autograd.profiler import record_function
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils.flop_counter import flop_registry

from benchmark.train.loop import autocast

PART = "part::"
_ONE = torch.zeros((), requires_grad=True)
EXPAND = ("encoder",)  # containers shown by their children (MILE's image encoder, lift-splat, BEV encoder)


@dataclass
class Row:
    forward_s: float = 0.0
    backward_s: float = 0.0
    forward_flop: float = 0.0
    backward_flop: float = 0.0


@dataclass
class Breakdown:
    """Seconds and FLOPs per iteration, by part; `rest` is what runs outside every part."""
    parts: dict[str, Row] = field(default_factory=dict)
    rest: Row = field(default_factory=Row)
    optimizer_s: float = 0.0
    data_s: float = 0.0
    matmul_flops: float = 0.0  # FLOP/s of a large fp32 matmul, same threads, same process

    @property
    def compute_s(self) -> float:
        return sum(r.forward_s + r.backward_s for r in (*self.parts.values(), self.rest))

    @property
    def flop(self) -> float:
        return sum(r.forward_flop + r.backward_flop for r in (*self.parts.values(), self.rest))

    @property
    def step_s(self) -> float:
        return self.compute_s + self.optimizer_s + self.data_s


def parts_of(model: nn.Module, batch: dict) -> dict[str, nn.Module]:
    """The model's children by name that its loss calls; a child it does not call as a module (a
    container whose layers the parent runs itself) or one of EXPAND, by its own children, likewise."""
    called: set[int] = set()
    handles = [m.register_forward_pre_hook(lambda m, a: called.add(id(m))) for m in model.modules()]
    try:
        with torch.no_grad():
            model.losses(batch)
    finally:
        for h in handles:
            h.remove()

    def walk(module: nn.Module, prefix: str, depth: int) -> dict[str, nn.Module]:
        out = {}
        for name, child in module.named_children():
            path = f"{prefix}{name}"
            if id(child) in called and not (depth == 0 and name in EXPAND and any(True for _ in child.children())):
                out[path] = child
            elif depth < 3:
                out.update(walk(child, path + ".", depth + 1))
        return out

    return walk(model, "", 0)


def matmul_rate(size: int = 2048, seconds: float = 1.0) -> float:
    """FLOP/s of a (size x size) @ (size x size) fp32 matmul, repeated for about `seconds`."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        a @ b
        n += 1
    return 2 * size**3 * n / elapsed


@contextmanager
def _around(model: nn.Module, parts: dict[str, nn.Module], enter, leave):
    """`enter(name)` and `leave(name)` hooked before and after each part's forward for one
    iteration; the hooks and the iteration's gradients are gone afterwards."""
    handles = [h for name, m in parts.items()
               for h in (m.register_forward_pre_hook(enter(name)), m.register_forward_hook(leave(name)))]
    try:
        yield
    finally:
        for h in handles:
            h.remove()
        model.zero_grad(set_to_none=True)


def _sequence_nr() -> int:
    """The autograd sequence number the next node will get (numbers grow with every node made)."""
    with torch.enable_grad():  # inside a frozen teacher's no_grad too
        return (_ONE * 1.0).grad_fn._sequence_nr() + 1


class _FlopMode(TorchDispatchMode):
    """Counts FLOPs (torch.utils.flop_counter's formulas) by part: a forward op by the part whose
    forward runs it, a backward op by the part whose forward made its autograd node."""

    def __init__(self, ranges: list[tuple[int, int, str]]) -> None:
        super().__init__()
        self.ranges, self.part, self.flop = ranges, "", {}

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        count = flop_registry.get(func._overloadpacket)
        if count is not None:
            node = torch._C._current_autograd_node()
            part = self.part if node is None else self.owner(node._sequence_nr())
            key = (part, node is not None)
            self.flop[key] = self.flop.get(key, 0) + count(*args, **kwargs, out_val=out)
        return out

    def owner(self, nr: int) -> str:
        k = bisect.bisect_right(self.ranges, (nr, math.inf, "")) - 1
        return self.ranges[k][2] if k >= 0 and self.ranges[k][0] <= nr < self.ranges[k][1] else ""


def _flops(model: nn.Module, batch: dict, precision: str, parts: dict[str, nn.Module]) -> dict[str, tuple[float, float]]:
    """(forward, backward) FLOPs of each part and of the rest ("" key), one iteration."""
    ranges: list[tuple[int, int, str]] = []
    mode = _FlopMode(ranges)

    def enter(name):
        def hook(module, args):
            mode.part, mode.start = name, _sequence_nr()
        return hook

    def leave(name):
        def hook(module, args, out):
            ranges.append((mode.start, _sequence_nr(), name))
            mode.part = ""
        return hook

    with _around(model, parts, enter, leave), mode:
        with autocast(torch.device("cpu"), precision):
            loss = model.losses(batch)["total"]
        loss.backward()
    return {name: (mode.flop.get((name, False), 0), mode.flop.get((name, True), 0)) for name in (*parts, "")}


def _shares(model: nn.Module, batch: dict, precision: str, parts: dict[str, nn.Module]) -> tuple[dict, dict]:
    """Each part's share of the forward and of the backward pass, from one profiled iteration."""
    open_ranges = {}

    def enter(name):
        def hook(module, args):
            open_ranges[name] = record_function(PART + name)
            open_ranges[name].__enter__()
        return hook

    def leave(name):
        def hook(module, args, out):
            open_ranges.pop(name).__exit__(None, None, None)
        return hook

    with _around(model, parts, enter, leave), torch.profiler.profile(
            activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        with record_function("step::forward"), autocast(torch.device("cpu"), precision):
            loss = model.losses(batch)["total"]
        with record_function("step::backward"):
            loss.backward()
    events = prof.events()
    forward = dict.fromkeys(parts, 0.0)
    backward = dict.fromkeys(parts, 0.0)
    totals = {"forward": 0.0, "backward": 0.0}
    owner = {}  # forward op's sequence number -> part
    for e in events:
        if e.name.startswith("step::"):
            totals[e.name[6:]] += e.cpu_time_total
        elif e.name.startswith(PART):
            forward[e.name[len(PART):]] += e.cpu_time_total
        elif e.sequence_nr >= 0 and not e.name.startswith("autograd::"):
            up = e.cpu_parent
            while up is not None and not up.name.startswith(PART):
                up = up.cpu_parent
            if up is not None:
                owner[e.sequence_nr] = up.name[len(PART):]
    for e in events:
        if e.name.startswith("autograd::engine::evaluate_function:") and e.sequence_nr in owner:
            backward[owner[e.sequence_nr]] += e.cpu_time_total
    return ({k: v / totals["forward"] for k, v in forward.items()},
            {k: v / totals["backward"] for k, v in backward.items()})


def breakdown(model: nn.Module, optimizer: torch.optim.Optimizer, batches: list[dict], precision: str,
              load_s: float, grad_clip: float, steps: int = 6) -> Breakdown:
    """Time `steps` plain iterations over `batches` (cycled; after two of warm-up), then split them
    by part. `load_s`: the seconds one batch took to read from the data set and collate;
    `grad_clip`: the training's (train.grad_clip), so that the optimiser step costs what it does."""
    parts = parts_of(model, batches[0])
    model.train()
    seconds = {"forward": 0.0, "backward": 0.0, "optimizer": 0.0}
    for k in range(steps + 2):
        batch = batches[k % len(batches)]
        t0 = time.perf_counter()
        with autocast(torch.device("cpu"), precision):
            loss = model.losses(batch)["total"]
        t1 = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        t2 = time.perf_counter()
        torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
        optimizer.step()
        t3 = time.perf_counter()
        if k >= 2:
            for key, dt in zip(seconds, (t1 - t0, t2 - t1, t3 - t2)):
                seconds[key] += dt / steps
    fwd_share, bwd_share = _shares(model, batches[0], precision, parts)
    flops = _flops(model, batches[0], precision, parts)
    out = Breakdown(optimizer_s=seconds["optimizer"], data_s=load_s, matmul_flops=matmul_rate())
    for name in parts:
        out.parts[name] = Row(fwd_share[name] * seconds["forward"], bwd_share[name] * seconds["backward"], *flops[name])
    out.rest = Row((1 - sum(fwd_share.values())) * seconds["forward"], (1 - sum(bwd_share.values())) * seconds["backward"],
                   *flops[""])
    return out


def table(b: Breakdown) -> list[str]:
    """The breakdown as aligned text lines: ms and GFLOP per iteration, GFLOP/s, shares."""
    lines = [f"  {'part':<22} {'fwd ms':>8} {'bwd ms':>8} {'GFLOP':>7} {'GFLOP/s':>8} {'share':>6}"]
    step = b.step_s

    def row(name: str, fwd_s: float, bwd_s: float, flop: float) -> str:
        rate = f"{flop / (fwd_s + bwd_s) / 1e9:8.1f}" if flop and fwd_s + bwd_s > 0 else f"{'':>8}"
        gflop = f"{flop / 1e9:7.2f}" if flop else f"{'':>7}"
        return (f"  {name:<22} {fwd_s * 1e3:8.1f} {bwd_s * 1e3:8.1f} {gflop} {rate} "
                f"{100 * (fwd_s + bwd_s) / step:5.1f}%")

    for name, r in sorted(b.parts.items(), key=lambda kv: -(kv[1].forward_s + kv[1].backward_s)):
        lines.append(row(name, r.forward_s, r.backward_s, r.forward_flop + r.backward_flop))
    lines.append(row("losses, glue", b.rest.forward_s, b.rest.backward_s, b.rest.forward_flop + b.rest.backward_flop))
    lines.append(row("optimiser step", b.optimizer_s, 0.0, 0.0))
    lines.append(row("data loading", b.data_s, 0.0, 0.0))
    achieved = b.flop / b.compute_s
    lines.append(f"  iteration {step * 1e3:.0f} ms ({1 / step:.2f} it/s): {b.flop / 1e9:.1f} GFLOP, forward and backward "
                 f"at {achieved / 1e9:.1f} GFLOP/s = {100 * achieved / b.matmul_flops:.0f}% of a 2048x2048 fp32 "
                 f"matmul's {b.matmul_flops / 1e9:.1f} GFLOP/s here; the whole iteration at "
                 f"{100 * b.flop / step / b.matmul_flops:.0f}%")
    return lines
