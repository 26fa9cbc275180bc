"""Gaussian diffusion with x0 prediction, independent of any network (improved-diffusion style).

A denoiser is any callable `model(x_t, t, cond) -> x0_hat` where `t` are timesteps of the
original (training) schedule and `cond` a dict the diffusion passes through untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal, Sequence

import numpy as np
import torch

Denoiser = Callable[[torch.Tensor, torch.Tensor, dict], torch.Tensor]
X0Guidance = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
X0Correction = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
Sampler = Literal["ddpm", "ddim"]
SAMPLERS: tuple[str, ...] = ("ddpm", "ddim")

TEXT_DROPPED = "text_dropped"
# Set by `classifier_free`: the batch is twice the same samples, with and without their text.
CFG_PAIR = "cfg_pair"


def cosine_betas(num_steps: int, s: float = 0.008, max_beta: float = 0.999) -> np.ndarray:
    """Nichol & Dhariwal's cosine schedule, float64."""
    def alpha_bar(u: float) -> float:
        return math.cos((u + s) / (1 + s) * math.pi / 2) ** 2

    return np.array([min(1 - alpha_bar((i + 1) / num_steps) / alpha_bar(i / num_steps), max_beta)
                     for i in range(num_steps)])


def respaced_timesteps(num_steps: int, sample_steps: int) -> np.ndarray:
    """`sample_steps` evenly spaced timesteps of a `num_steps` schedule, always keeping 0 and the
    last (one step: the last alone)."""
    if not 1 <= sample_steps <= num_steps:
        raise ValueError(f"sample_steps must be in [1, {num_steps}], got {sample_steps}")
    if sample_steps == 1:  # one step denoises from pure noise: the last step, not the first
        return np.array([num_steps - 1])
    return np.unique(np.round(np.linspace(0, num_steps - 1, sample_steps)).astype(np.int64))


Generators = torch.Generator | Sequence[torch.Generator] | None


def randn(shape: tuple[int, ...], generator: Generators, device: torch.device | str = "cpu") -> torch.Tensor:
    """Gaussian noise; a sequence of generators draws each sample from its own generator, so a
    sample's noise does not depend on the rest of its batch."""
    if generator is None or isinstance(generator, torch.Generator):
        return torch.randn(shape, generator=generator, device=device)
    if len(generator) != shape[0]:
        raise ValueError(f"{len(generator)} generators for a batch of {shape[0]}")
    return torch.stack([torch.randn(shape[1:], generator=g) for g in generator]).to(device)


def _gather(values: np.ndarray, t: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    out = torch.as_tensor(values, dtype=like.dtype, device=like.device)[t]
    return out.reshape(-1, *([1] * (like.ndim - 1)))


@dataclass(frozen=True)
class X0Penalty:
    """A named objective of the predicted x0, added to the training loss with `weight`: a scalar,
    or with `signal_weighted` per-sample costs (B,) averaged with weights abar_t, the share of
    signal in each sample's x_t. At high noise x0_hat is a conditional mean, which may break a
    constraint that no single motion breaks (a blur of sitting bodies sinks into the chair);
    penalising it there fights the MSE."""

    name: str
    weight: float
    objective: Callable[[torch.Tensor], torch.Tensor]
    signal_weighted: bool = False


def loss_terms(velocity_weight: float = 0.0, penalties: Sequence[str] = (), acceleration_weight: float = 0.0) -> list[str]:
    """The keys `GaussianDiffusion.training_loss` returns for these settings, in order
    (`penalties`: the names of the x0 penalties' terms)."""
    return (["mse", "x0_mse", "known_mse"] + ["velocity"] * bool(velocity_weight)
            + ["acceleration"] * bool(acceleration_weight) + list(penalties) + ["total"])


def difference_mse(x0_hat: torch.Tensor, x0: torch.Tensor, valid: torch.Tensor, order: int) -> torch.Tensor:
    """MSE of the `order`-th frame differences of `x0_hat` against those of `x0` (B, N, D), over
    the differences whose `order + 1` frames are all valid."""
    both = valid
    for _ in range(order):
        both = both[:, 1:] & both[:, :-1]
    weight = both.to(x0.dtype)[..., None].expand(-1, -1, x0.shape[-1])
    error = (x0_hat.diff(n=order, dim=1) - x0.diff(n=order, dim=1)) ** 2
    return (error * weight).sum() / weight.sum().clamp(min=1.0)


class GaussianDiffusion:
    """Forward process, x0-prediction loss and ancestral sampling for one beta schedule.

    Args:
        betas: (T,) variances.
        timestep_map: model timestep of each of the T steps (identity for the training
            schedule; the kept original steps for a respaced one).
    """

    def __init__(self, betas: np.ndarray, timestep_map: np.ndarray | None = None) -> None:
        self.betas = np.asarray(betas, dtype=np.float64)
        self.num_steps = len(self.betas)
        self.timestep_map = np.arange(self.num_steps) if timestep_map is None else np.asarray(timestep_map)
        alphas = 1.0 - self.betas
        self.alphas_cumprod = np.cumprod(alphas)
        self.alphas_cumprod_prev = np.append(1.0, self.alphas_cumprod[:-1])
        self.sqrt_alphas_cumprod = np.sqrt(self.alphas_cumprod)
        self.sqrt_one_minus_alphas_cumprod = np.sqrt(1.0 - self.alphas_cumprod)
        self.posterior_variance = self.betas * (1.0 - self.alphas_cumprod_prev) / (1.0 - self.alphas_cumprod)
        # Clip the first (zero) variance as improved-diffusion does, for the log.
        # (A one-step process has no posterior step: its variance is never read.)
        first = self.posterior_variance[1] if self.num_steps > 1 else self.betas[0]
        self.posterior_log_variance = np.log(np.append(first, self.posterior_variance[1:]))
        self.posterior_mean_coef1 = self.betas * np.sqrt(self.alphas_cumprod_prev) / (1.0 - self.alphas_cumprod)
        self.posterior_mean_coef2 = (1.0 - self.alphas_cumprod_prev) * np.sqrt(alphas) / (1.0 - self.alphas_cumprod)

    @classmethod
    def cosine(cls, num_steps: int = 1000) -> GaussianDiffusion:
        """The training process with a cosine schedule."""
        return cls(cosine_betas(num_steps))

    def respaced(self, sample_steps: int) -> GaussianDiffusion:
        """The same marginals on `sample_steps` kept steps, with the matching betas."""
        kept = respaced_timesteps(self.num_steps, sample_steps)
        abar = self.alphas_cumprod[kept]
        betas = 1.0 - abar / np.append(1.0, abar[:-1])
        return GaussianDiffusion(betas, self.timestep_map[kept])

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t ~ q(x_t | x0)."""
        return _gather(self.sqrt_alphas_cumprod, t, x0) * x0 + _gather(self.sqrt_one_minus_alphas_cumprod, t, x0) * noise

    def q_posterior(self, x0: torch.Tensor, xt: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and log variance of q(x_{t-1} | x_t, x0)."""
        mean = _gather(self.posterior_mean_coef1, t, xt) * x0 + _gather(self.posterior_mean_coef2, t, xt) * xt
        return mean, _gather(self.posterior_log_variance, t, xt)

    def model_timesteps(self, t: torch.Tensor) -> torch.Tensor:
        """Indices of this process -> timesteps the denoiser was trained with."""
        return torch.as_tensor(self.timestep_map, device=t.device)[t]

    def training_loss(self, model: Denoiser, x0: torch.Tensor, cond: dict, valid: torch.Tensor,
                      generator: torch.Generator | None = None, known_weight: float = 1.0,
                      penalties: Sequence[X0Penalty] = (), velocity_weight: float = 0.0,
                      acceleration_weight: float = 0.0, channel_weight: torch.Tensor | None = None
                      ) -> dict[str, torch.Tensor]:
        """The loss terms of the denoiser's prediction at a uniform random step, as named 0-d tensors.

        MSEs are in normalised units (the data's per-channel standardisation); each penalty in
        its own units (metres for the trainer's floor collision, foot contact and chair
        penetration). Keys, in
        `loss_terms` order:

        - "mse": the masked MSE that is optimised, sum(w * (x0_hat - x0)^2) / sum(w) with
          w = valid * (1 + (known_weight - 1) * known_mask) * channel_weight: the w-weighted
          mean of the next two.
        - "x0_mse": the MSE over the free (not imposed) valid values.
        - "known_mse": the MSE over the imposed valid values (`cond["known_mask"]`, e.g. start
          and goal); 0 without a known_mask.
        - "velocity" (only when velocity_weight != 0): MDM's velocity loss, the MSE of the
          frame-to-frame differences between consecutive valid frames, unweighted.
        - "acceleration" (only when acceleration_weight != 0): the same for the second
          differences. The x0 MSE weighs every frequency of the error alike, so a short training
          leaves a frame-to-frame jitter in x0 that costs it almost nothing; this term is
          nearly all jitter (true accelerations are tiny) and makes it cost.
        - each penalty's `name`: `objective(x0_hat)` (for a `signal_weighted` one the
          abar_t-weighted mean of its per-sample costs), without its weight.
        - "total": mse + velocity_weight * velocity + acceleration_weight * acceleration + the
          sum of weight * penalty, the one to backpropagate; every other term is detached (for
          logging).

        Args:
            x0: (B, N, D) clean motions; valid: (B, N) bool, False on padding.
            known_weight: weight of the values given in `cond["known_mask"]` (e.g. start and goal)
                relative to the others: above 1 the model learns to reach its constraints.
            penalties: scalar objectives of the predicted x0 (e.g. scene collisions), each added
                to the MSE with its weight.
            velocity_weight, acceleration_weight: weights of the difference losses.
            channel_weight: (D,) weight of each channel in the MSE (None: all 1), e.g. more on
                the absolute root that 5 of the body's 268 channels would otherwise barely move.
        """
        t = torch.randint(0, self.num_steps, (x0.shape[0],), generator=generator, device=x0.device)
        noise = torch.randn(x0.shape, generator=generator, device=x0.device, dtype=x0.dtype)
        x0_hat = model(self.q_sample(x0, t, noise), self.model_timesteps(t), cond)
        squared = (x0_hat - x0) ** 2
        valid_values = valid.to(x0.dtype)[..., None]
        weight = valid_values
        if known_weight != 1.0 and "known_mask" in cond:
            weight = weight * (1.0 + (known_weight - 1.0) * cond["known_mask"].to(x0.dtype))
        if channel_weight is not None:
            weight = weight * channel_weight.to(device=x0.device, dtype=x0.dtype)
        weight = weight.expand_as(x0)
        mse = (squared * weight).sum() / weight.sum().clamp(min=1.0)
        terms = {"mse": mse.detach()}
        with torch.no_grad():
            known = cond["known_mask"].to(x0.dtype) if "known_mask" in cond else torch.zeros_like(x0)
            for name, mask in (("x0_mse", valid_values * (1.0 - known)), ("known_mse", valid_values * known)):
                mask = mask.expand_as(x0)
                terms[name] = (squared * mask).sum() / mask.sum().clamp(min=1.0)
        total = mse
        for name, order, term_weight in (("velocity", 1, velocity_weight), ("acceleration", 2, acceleration_weight)):
            if term_weight:
                value = difference_mse(x0_hat, x0, valid, order)
                terms[name] = value.detach()
                total = total + term_weight * value
        for penalty in penalties:
            value = penalty.objective(x0_hat)
            if penalty.signal_weighted:
                value = (value * _gather(self.alphas_cumprod, t, value)).mean()
            terms[penalty.name] = value.detach()
            total = total + penalty.weight * value
        terms["total"] = total
        return terms

    def predict_x0(self, model: Denoiser, xt: torch.Tensor, t: torch.Tensor, cond: dict,
                   x0_guidance: X0Guidance | None = None) -> torch.Tensor:
        """The denoiser's x0 at step index t, adjusted by `x0_guidance(x0, xt, t)` if given
        (the hook may differentiate x0 w.r.t. xt)."""
        model_t = self.model_timesteps(t)
        if x0_guidance is None:
            with torch.no_grad():
                return model(xt, model_t, cond)
        with torch.enable_grad():
            xt = xt.detach().requires_grad_(True)
            return x0_guidance(model(xt, model_t, cond), xt, model_t).detach()

    @torch.no_grad()
    def sample(self, model: Denoiser, shape: tuple[int, ...], cond: dict, **kwargs) -> torch.Tensor:
        """Ancestral sampling from noise; returns x0 of `shape` (see `sample_with_prediction`)."""
        return self.sample_with_prediction(model, shape, cond, **kwargs)[0]

    @torch.no_grad()
    def sample_with_prediction(self, model: Denoiser, shape: tuple[int, ...], cond: dict, *,
                               known: torch.Tensor | None = None, known_mask: torch.Tensor | None = None,
                               x0_guidance: X0Guidance | None = None, x0_correction: X0Correction | None = None,
                               generator: Generators = None, sampler: Sampler = "ddpm",
                               device: torch.device | str = "cpu") -> tuple[torch.Tensor, torch.Tensor]:
        """Sampling from noise; returns the sample and the model's own x0 prediction at the final
        step before the imposition (the imposed frames make errors measured on the sample zero
        by construction; measure them on the prediction).

        At every step the predicted x0 goes through `x0_guidance`, then `x0_correction(x0, t)` (a
        change of x0 without gradients, e.g. the trajectory blend or the foot planting), then the
        imposition x0 = m * known + (1 - m) * x0 (`known_mask` m); the sample satisfies the
        imposition exactly. `sampler` "ddpm" steps by the ancestral posterior (fresh noise at
        every step), "ddim" by DDIM with eta 0 (Song et al. 2021: the noise the step implies is
        kept, no fresh noise after the first draw), which needs fewer steps for the same motion.
        """
        if sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {sampler!r} ({' or '.join(SAMPLERS)})")
        x = randn(shape, generator, device)
        predicted = x
        for i in reversed(range(self.num_steps)):
            t = torch.full((shape[0],), i, dtype=torch.long, device=device)
            x0 = self.predict_x0(model, x, t, cond, x0_guidance)
            if x0_correction is not None:
                x0 = x0_correction(x0, self.model_timesteps(t))
            predicted = x0
            if known is not None:
                x0 = torch.where(known_mask.bool(), known, x0)
            if i == 0:
                x = x0
            elif sampler == "ddim":
                x = self.ddim_step(x0, x, t)
            else:
                mean, log_var = self.q_posterior(x0, x, t)
                x = mean + torch.exp(0.5 * log_var) * randn(shape, generator, device)
        return x, predicted

    def ddim_step(self, x0: torch.Tensor, xt: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x_{t-1} of deterministic DDIM: x0 noised again with the noise x_t implies,
        eps = (x_t - sqrt(abar_t) x0) / sqrt(1 - abar_t)."""
        eps = (xt - _gather(self.sqrt_alphas_cumprod, t, xt) * x0) / _gather(self.sqrt_one_minus_alphas_cumprod, t, xt)
        previous = _gather(self.alphas_cumprod_prev, t, xt)
        return previous.sqrt() * x0 + (1.0 - previous).sqrt() * eps


def classifier_free(model: Denoiser, scale: float) -> Denoiser:
    """out = uncond + s * (cond - uncond); uncond sets `cond[TEXT_DROPPED]` for every sample.

    Both halves run as one forward pass of twice the batch: every tensor of `cond` whose first
    dimension is the batch is repeated (the rest is passed as is), which halves the per-step
    overhead of small batches (one motion at a time in `generate`)."""
    if scale == 1.0:
        return model

    def guided(xt: torch.Tensor, t: torch.Tensor, cond: dict) -> torch.Tensor:
        batch = xt.shape[0]
        doubled = {key: torch.cat([value, value]) if isinstance(value, torch.Tensor) and value.ndim
                   and value.shape[0] == batch else value for key, value in cond.items()}
        kept = cond.get(TEXT_DROPPED, torch.zeros(batch, dtype=torch.bool, device=xt.device))
        doubled[TEXT_DROPPED] = torch.cat([kept, torch.ones(batch, dtype=torch.bool, device=xt.device)])
        doubled[CFG_PAIR] = True
        both = model(torch.cat([xt, xt]), torch.cat([t, t]), doubled)
        conditional, unconditional = both[:batch], both[batch:]
        return unconditional + scale * (conditional - unconditional)

    return guided


def once_per_pair(function: Callable[[torch.Tensor, dict], torch.Tensor], xt: torch.Tensor,
                  cond: dict) -> torch.Tensor:
    """`function(xt, cond)` of a per-sample quantity that does not read the text: on the first
    half of a classifier-free pair (`CFG_PAIR`), repeated for the second; else as is."""
    if not cond.get(CFG_PAIR):
        return function(xt, cond)
    half = xt.shape[0] // 2
    first = {key: value[:half] if isinstance(value, torch.Tensor) and value.ndim and value.shape[0] == 2 * half
             else value for key, value in cond.items()}
    out = function(xt[:half], first)
    return torch.cat([out, out])


def objective_guidance(objective: Callable[[torch.Tensor], torch.Tensor], alpha: float) -> X0Guidance:
    """x0_guidance hook x~0 = x^0 - alpha * grad_{x_t} J(x^0), skipped at the final step (t = 0).

    `objective(x0)` returns per-sample costs (B,); their sum is differentiated.
    """

    def hook(x0: torch.Tensor, xt: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if bool((t == 0).all()):
            return x0
        grad, = torch.autograd.grad(objective(x0).sum(), xt)
        return x0 - alpha * grad

    return hook
