"""The recurrent state-space model: deterministic h (GRU), stochastic s (Gaussian).

Two verbs, as pydreamer's and MILE's transition model:
  imagine_step(h, s, a):    h' = GRU(pre(s), h); prior p(s' | h', a)       -> sample the prior
  observe_step(h, s, a, x): the same, then posterior q(s' | h', x, a)     -> sample the posterior
sigma = 2 * sigmoid(x / 2) + 0.1. Observation dropout (the paper's regulariser) takes the prior
sample instead of the posterior at a time step, one draw per step for the whole batch, t > 0.
States are vectors (B, S) or, for the spatial-latent ablation, grids (B, C, H, W).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import nn

from benchmark.typed import ConfigError, late


@dataclass(frozen=True)
class RssmConfig:
    hidden: int = 1024  # h
    state: int = 512  # s
    action_embedding: int = 64
    observation_dropout: float = 0.15  # released code; the paper's table says 0.25
    spatial: tuple[int, int, int] | None = None  # (C, H, W): h and s are C x H x W grids
    # Off the paper (None: its initialisation, sigma 1.1): the posterior's sigma at initialisation, by
    # the bias of its last layer, set with +model.rssm.posterior_sigma_init=S (0.1 < S < 2.1). With
    # sigma 1.1 the sampled state starts as noise over a mean that hardly varies between frames.
    posterior_sigma_init: float | None = late(None)

    def __post_init__(self) -> None:
        v = self.posterior_sigma_init
        if v is not None and not 0.1 < v < 2.1:
            raise ConfigError(f"model.rssm.posterior_sigma_init: a sigma between 0.1 and 2.1 (2 sigmoid + 0.1), got {v}")


class Gaussian(NamedTuple):
    mu: torch.Tensor
    sigma: torch.Tensor


def gaussian(params: torch.Tensor) -> Gaussian:
    mu, raw = params.chunk(2, dim=1)
    return Gaussian(mu, 2 * torch.sigmoid(raw / 2) + 0.1)


def sigma_bias(sigma: float) -> float:
    """The raw value at which `gaussian` gives `sigma`."""
    return 2 * math.log((sigma - 0.1) / 2 / (1 - (sigma - 0.1) / 2))


class Rollout(NamedTuple):
    h: torch.Tensor  # (T, B, H)
    s: torch.Tensor  # (T, B, S)
    prior: Gaussian  # of (T, B, S)
    posterior: Gaussian
    dropped: torch.Tensor  # (T,) bool: steps that took the prior sample (observation dropout)


class ConvGRUCell(nn.Module):
    """A GRU cell whose gates are 3x3 convolutions: the recurrent cell of spatial latent states."""

    def __init__(self, c_in: int, c_hidden: int) -> None:
        super().__init__()
        self.gates = nn.Conv2d(c_in + c_hidden, 2 * c_hidden, 3, padding=1)
        self.candidate = nn.Conv2d(c_in + c_hidden, c_hidden, 3, padding=1)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        reset, update = torch.sigmoid(self.gates(torch.cat([x, h], dim=1))).chunk(2, dim=1)
        candidate = torch.tanh(self.candidate(torch.cat([x, reset * h], dim=1)))
        return (1 - update) * h + update * candidate


class Rssm(nn.Module):
    def __init__(self, cfg: RssmConfig, embedding: int, action_dim: int = 2) -> None:
        super().__init__()
        self.cfg = cfg
        a = cfg.action_embedding
        self.action = nn.Sequential(nn.Linear(action_dim, a), nn.LeakyReLU(inplace=True))
        if cfg.spatial is None:
            h, s = cfg.hidden, cfg.state
            self.pre_gru = nn.Sequential(nn.Linear(s, h), nn.LeakyReLU(inplace=True))
            self.gru = nn.GRUCell(h, h)
            self.prior = nn.Sequential(nn.Linear(h + a, h), nn.LeakyReLU(inplace=True), nn.Linear(h, 2 * s))
            self.posterior = nn.Sequential(nn.Linear(h + embedding + a, h + embedding), nn.LeakyReLU(inplace=True),
                                           nn.Linear(h + embedding, 2 * s))
        else:
            c = cfg.spatial[0]

            def conv_net(c_in: int) -> nn.Sequential:
                return nn.Sequential(nn.Conv2d(c_in, c, 3, padding=1), nn.LeakyReLU(inplace=True),
                                     nn.Conv2d(c, 2 * c, 3, padding=1))

            self.pre_gru = nn.Sequential(nn.Conv2d(c, c, 3, padding=1), nn.LeakyReLU(inplace=True))
            self.gru = ConvGRUCell(c, c)
            self.prior = conv_net(c + a)
            self.posterior = conv_net(c + embedding + a)
        if cfg.posterior_sigma_init is not None:
            last = self.posterior[-1]
            with torch.no_grad():
                last.bias[last.bias.shape[0] // 2:] = sigma_bias(cfg.posterior_sigma_init)

    def initial(self, batch: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
        """Zero (h, s), the state before the first frame."""
        cfg = self.cfg
        if cfg.spatial is None:
            return torch.zeros(batch, cfg.hidden, device=device), torch.zeros(batch, cfg.state, device=device)
        c, hh, ww = cfg.spatial
        return torch.zeros(batch, c, hh, ww, device=device), torch.zeros(batch, c, hh, ww, device=device)

    def _with_action(self, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        a = self.action(action)  # (B, A)
        if x.dim() == 4:
            a = a[:, :, None, None].expand(-1, -1, *x.shape[-2:])
        return torch.cat([x, a], dim=1)

    def imagine_step(self, h: torch.Tensor, s: torch.Tensor, action: torch.Tensor,
                     sample: bool = True) -> tuple[torch.Tensor, torch.Tensor, Gaussian]:
        """(h', s' from the prior, prior) after `action` from state (h, s)."""
        h = self.gru(self.pre_gru(s), h)  # (B, H)
        prior = gaussian(self.prior(self._with_action(h, action)))  # (B, S) each
        s = prior.mu + prior.sigma * torch.randn_like(prior.mu) if sample else prior.mu
        return h, s, prior

    def observe_step(self, h: torch.Tensor, s: torch.Tensor, action: torch.Tensor, embedding: torch.Tensor,
                     sample: bool = True) -> tuple[torch.Tensor, torch.Tensor, Gaussian, Gaussian]:
        """(h', s' from the posterior, prior, posterior) after `action` and observing `embedding`."""
        h, s_prior, prior = self.imagine_step(h, s, action, sample)
        posterior = gaussian(self.posterior(self._with_action(torch.cat([h, embedding], dim=1), action)))
        s = posterior.mu + posterior.sigma * torch.randn_like(posterior.mu) if sample else posterior.mu
        return h, s, prior, posterior

    def forward(self, embeddings: torch.Tensor, actions: torch.Tensor, dropout: bool = False,
                sample: bool = True) -> Rollout:
        """Observe a sequence. embeddings (T, B, E), actions (T, B, 2): actions[t] is the action taken
        at t, so step t transitions with actions[t-1] (zero at t = 0); `sample=False` takes the
        posterior's mean at every step (a probe of what the mean holds)."""
        T, B = embeddings.shape[:2]
        h, s = self.initial(B, embeddings.device)
        previous = torch.zeros_like(actions[0])
        hs, ss, priors, posts, dropped = [], [], [], [], []
        for t in range(T):
            h, s_post, prior, post = self.observe_step(h, s, previous, embeddings[t], sample)
            drop = dropout and t > 0 and bool(torch.rand(()) < self.cfg.observation_dropout)
            s = prior.mu + prior.sigma * torch.randn_like(prior.mu) if drop else s_post
            hs.append(h)
            ss.append(s)
            priors.append(prior)
            posts.append(post)
            dropped.append(drop)
            previous = actions[t]
        stack = torch.stack
        return Rollout(stack(hs), stack(ss), Gaussian(stack([p.mu for p in priors]), stack([p.sigma for p in priors])),
                       Gaussian(stack([p.mu for p in posts]), stack([p.sigma for p in posts])), torch.tensor(dropped))
