"""Test-time guidance of the predicted x0 (paper §3.1-3.4), the mechanism: weighted objectives.

An objective maps predicted motions in metres (navigation roots (B, N, 5) or 268-d interaction
vectors (B, N, 268), canonical frame) to per-sample costs (B,); the navigation's (goal J_g,
floor collision J_c) are in `model.nav.guidance`, the body's (goal J_g, chair penetration J_p)
in `model.body.guidance`. Weighted objectives (`GuidanceTerm`) become the sampler's hook
`model.core.diffusion.objective_guidance` on normalised x0 (`x0_guidance`: the paper's gradient
through the denoiser, skipping the final step) or its x0 correction (`x0_descent`: a step on x0
itself, in metres, at every step).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from model.core.diffusion import X0Correction, X0Guidance, objective_guidance

Objective = Callable[[torch.Tensor], torch.Tensor]


def last_frames(motion: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """(B, D) the last valid frame of each motion (B, N, D)."""
    return motion[torch.arange(len(motion), device=motion.device), lengths.to(motion.device) - 1]


@dataclass(frozen=True)
class GuidanceTerm:
    """One weighted objective of the test-time guidance (on motions in metres).

    `through_network` (the paper's form, `x0_guidance`): x~0 = x^0 - w * grad_{x_t} J(x^0),
    differentiated through the denoiser, at every step but the last; the goal term needs it,
    since its cost sits on an imposed frame and only the network carries it to the frames
    before. Otherwise (`x0_descent`): a gradient step of w * J on the predicted x0 itself, in
    metres, at every step including the last. The chair penetration J_p is such a term: through
    the network it barely moved the limbs, and without the last step the network's final
    prediction put back most of what the earlier steps had pushed out (docs/results.md).
    """

    weight: float
    objective: Objective
    through_network: bool = True


def x0_guidance(terms: Sequence[GuidanceTerm], mean: torch.Tensor, std: torch.Tensor) -> X0Guidance | None:
    """The sampler hook of the weighted sum of the through-network `terms` on normalised x0
    (`x * std + mean`); None when none has a positive weight."""
    used = [term for term in terms if term.through_network and term.weight > 0]
    if not used:
        return None

    def total(x0: torch.Tensor) -> torch.Tensor:
        motion = x0 * std.to(x0) + mean.to(x0)
        return sum(term.weight * term.objective(motion) for term in used)

    return objective_guidance(total, 1.0)


def x0_descent(terms: Sequence[GuidanceTerm], mean: torch.Tensor, std: torch.Tensor,
               channels: slice = slice(None)) -> X0Correction | None:
    """The sampler's x0 correction of the direct `terms`: at every step, the final one included,
    one step down the gradient of their weighted sum w.r.t. the motion in its own units
    (metres), on `channels` of the motion only (e.g. the pose about the pelvis, leaving the
    pelvis trajectory to the goal term); None when none has a positive weight.

    The step is taken in metres, not in normalised units, where it would be scaled per channel
    by the squared spread of the data and be dominated by the pelvis's position in the room."""
    used = [term for term in terms if not term.through_network and term.weight > 0]
    if not used:
        return None

    def correction(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        with torch.enable_grad():
            motion = (x0.detach() * std.to(x0) + mean.to(x0)).requires_grad_(True)
            grad, = torch.autograd.grad(sum(term.weight * term.objective(motion).sum() for term in used), motion)
        step = torch.zeros_like(grad)
        step[..., channels] = grad[..., channels]
        return x0 - step / std.to(x0)

    return correction


def objective_values(terms: dict[str, Objective], motion: np.ndarray | torch.Tensor) -> dict[str, float]:
    """Each objective's mean over the batch of `motion` (metres), for reports."""
    motion = torch.as_tensor(np.asarray(motion, np.float32))
    with torch.no_grad():
        return {name: float(f(motion).mean()) for name, f in terms.items()}
