import numpy as np
import pytest
import torch

from model.diffusion import (TEXT_DROPPED, GaussianDiffusion, classifier_free, cosine_betas,
                             objective_guidance, respaced_timesteps)


def test_cosine_schedule_goes_from_clean_to_noise():
    betas = cosine_betas(1000)
    abar = np.cumprod(1 - betas)
    assert betas.shape == (1000,) and np.all(np.diff(abar) < 0)
    assert abar[0] > 0.999 and abar[-1] < 1e-4


def test_respacing_keeps_marginals_at_kept_steps():
    full = GaussianDiffusion.cosine(1000)
    spaced = full.respaced(50)
    kept = respaced_timesteps(1000, 50)
    assert spaced.num_steps == 50 and kept[0] == 0 and kept[-1] == 999
    np.testing.assert_allclose(spaced.alphas_cumprod, full.alphas_cumprod[kept], rtol=1e-10)
    assert spaced.model_timesteps(torch.tensor([0, 49])).tolist() == [0, 999]


def test_q_sample_matches_closed_form_moments():
    d = GaussianDiffusion.cosine(100)
    x0 = torch.full((20000, 1), 2.0)
    t = torch.full((20000,), 60)
    xt = d.q_sample(x0, t, torch.randn(x0.shape, generator=torch.Generator().manual_seed(0)))
    assert abs(xt.mean() - 2.0 * d.sqrt_alphas_cumprod[60]) < 0.03
    assert abs(xt.std() - d.sqrt_one_minus_alphas_cumprod[60]) < 0.03


def test_training_loss_ignores_padding():
    d = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(2, 4, 3)
    valid = torch.tensor([[True, True, False, False]] * 2)

    def model(xt, t, cond):
        out = torch.zeros_like(xt)
        out[:, 2:] = 100.0  # wrong only on padding
        return out

    assert d.training_loss(model, x0, {}, valid) == 0.0
    assert d.training_loss(model, x0, {}, torch.ones(2, 4, dtype=torch.bool)) > 1000


def _start_goal_known(batch: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Random known values (batch, 6, 5) and a mask on the first and last frames."""
    known = torch.randn(batch, 6, 5)
    mask = torch.zeros_like(known)
    mask[:, 0], mask[:, -1] = 1, 1
    return known, mask


def test_sample_imposes_known_values_exactly_and_is_seeded():
    d = GaussianDiffusion.cosine(100).respaced(10)
    known, mask = _start_goal_known(3)

    def model(xt, t, cond):
        return 0.5 * xt

    gens = lambda: [torch.Generator().manual_seed(i) for i in range(3)]  # noqa: E731
    out = d.sample(model, known.shape, {}, known=known, known_mask=mask, generator=gens())
    assert torch.equal(out[:, 0], known[:, 0]) and torch.equal(out[:, -1], known[:, -1])
    assert not torch.equal(out[:, 1], known[:, 1])
    assert torch.equal(out, d.sample(model, known.shape, {}, known=known, known_mask=mask, generator=gens()))
    # A sample's noise depends only on its own generator.
    alone = d.sample(model, (1, 6, 5), {}, known=known[1:2], known_mask=mask[1:2],
                     generator=[torch.Generator().manual_seed(1)])
    torch.testing.assert_close(alone[0], out[1])


def test_prediction_is_the_models_final_x0_before_imposition():
    d = GaussianDiffusion.cosine(100).respaced(5)
    known, mask = _start_goal_known(2)

    def model(xt, t, cond):
        return torch.full_like(xt, 7.0)

    sample, predicted = d.sample_with_prediction(model, known.shape, {}, known=known, known_mask=mask,
                                                 generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(predicted, torch.full_like(known, 7.0))
    torch.testing.assert_close(sample, torch.where(mask.bool(), known, predicted))


def test_classifier_free_guidance_combines_cond_and_uncond():
    def model(xt, t, cond):
        dropped = cond.get(TEXT_DROPPED)
        value = 1.0 if dropped is not None and bool(dropped.all()) else 3.0
        return torch.full_like(xt, value)

    guided = classifier_free(model, 2.5)
    out = guided(torch.zeros(2, 3, 1), torch.zeros(2, dtype=torch.long), {})
    torch.testing.assert_close(out, torch.full((2, 3, 1), 1.0 + 2.5 * (3.0 - 1.0)))
    assert classifier_free(model, 1.0) is model


def test_x0_guidance_and_blend_hooks_steer_samples():
    d = GaussianDiffusion.cosine(100).respaced(20)

    def model(xt, t, cond):
        return 0.9 * xt  # differentiable in xt

    target = torch.full((2, 4, 1), 3.0)
    hook = objective_guidance(lambda x0: ((x0 - target) ** 2).flatten(1).sum(1), alpha=0.5)
    free = d.sample(model, (2, 4, 1), {}, generator=torch.Generator().manual_seed(0))
    guided = d.sample(model, (2, 4, 1), {}, x0_guidance=hook, generator=torch.Generator().manual_seed(0))
    assert (guided - target).abs().mean() < (free - target).abs().mean()
    calls = []

    def blend(x0, t):
        calls.append(int(t[0]))
        return torch.zeros_like(x0)

    out = d.sample(model, (2, 4, 1), {}, blend=blend, generator=torch.Generator().manual_seed(0))
    assert torch.equal(out, torch.zeros_like(out)) and len(calls) == 20 and calls[-1] == 0


def test_respacing_rejects_bad_step_counts():
    with pytest.raises(ValueError):
        respaced_timesteps(100, 0)


def test_known_weight_scales_the_loss_of_imposed_values():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(1, 4, 2)
    x0[0, 3] = 2.0  # only the last (goal) frame is wrong for a model that predicts zeros
    mask = torch.zeros(1, 4, 2)
    mask[0, 3] = 1.0
    cond = {"known_mask": mask}
    zeros = lambda x, t, c: torch.zeros_like(x)  # noqa: E731
    valid = torch.ones(1, 4, dtype=torch.bool)
    plain = diffusion.training_loss(zeros, x0, cond, valid)
    weighted = diffusion.training_loss(zeros, x0, cond, valid, known_weight=10.0)
    assert float(plain) == pytest.approx(4.0 * 2 / 8)
    assert float(weighted) == pytest.approx(10 * 4.0 * 2 / (6 + 10 * 2))


def test_x0_penalty_is_added_on_the_models_prediction():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(2, 4, 3)
    valid = torch.ones(2, 4, dtype=torch.bool)
    prediction = torch.full((2, 4, 3), 0.5)
    seen = []

    def penalty(x0_hat):
        seen.append(x0_hat)
        return 7.0 * x0_hat.mean()

    plain = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid)
    penalised = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid, x0_penalty=penalty)
    assert torch.equal(seen[0], prediction)
    assert float(penalised) == pytest.approx(float(plain) + 3.5)


def test_velocity_loss_compares_frame_differences_of_valid_frames():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(1, 4, 1)
    valid = torch.tensor([[True, True, True, False]])
    prediction = torch.tensor([[[0.0], [1.0], [0.0], [50.0]]])  # jitters on valid frames, wild on padding
    plain = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid)
    with_velocity = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid, velocity_weight=3.0)
    assert float(plain) == pytest.approx(1 / 3)
    assert float(with_velocity) == pytest.approx(1 / 3 + 3.0 * (1 + 1) / 2)
