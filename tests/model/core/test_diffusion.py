import numpy as np
import pytest
import torch

from model.core.diffusion import (
    TEXT_DROPPED,
    GaussianDiffusion,
    X0Penalty,
    classifier_free,
    cosine_betas,
    difference_mse,
    loss_terms,
    objective_guidance,
    respaced_timesteps,
)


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

    assert d.training_loss(model, x0, {}, valid)["total"] == 0.0
    assert d.training_loss(model, x0, {}, torch.ones(2, 4, dtype=torch.bool))["total"] > 1000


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


def test_ddim_keeps_the_noise_of_its_first_draw_on_the_line_to_a_fixed_x0():
    """Deterministic DDIM: with a denoiser that always predicts x0*, every x_t after the first
    is sqrt(abar_t) x0* + sqrt(1 - abar_t) z for the noise z the first draw implies, and it
    ends on x0*."""
    d = GaussianDiffusion.cosine(100).respaced(8)
    target = torch.linspace(-1.0, 1.0, 12).reshape(1, 4, 3)
    seen = []

    def model(xt, t, cond):
        seen.append(xt.clone())
        return target.clone()

    out = d.sample(model, tuple(target.shape), {}, generator=torch.Generator().manual_seed(3), sampler="ddim")
    first = torch.randn(tuple(target.shape), generator=torch.Generator().manual_seed(3))
    last = d.num_steps - 1
    noise = (first - d.sqrt_alphas_cumprod[last] * target) / d.sqrt_one_minus_alphas_cumprod[last]
    assert torch.equal(seen[0], first)
    for i, xt in zip(reversed(range(d.num_steps)), seen):
        expected = d.sqrt_alphas_cumprod[i] * target + d.sqrt_one_minus_alphas_cumprod[i] * noise
        torch.testing.assert_close(xt, expected.float(), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(out, target)
    # The ancestral sampler draws fresh noise at every step: off that line.
    seen.clear()
    d.sample(model, tuple(target.shape), {}, generator=torch.Generator().manual_seed(3))
    i = d.num_steps - 2
    off = d.sqrt_alphas_cumprod[i] * target + d.sqrt_one_minus_alphas_cumprod[i] * noise
    assert not torch.allclose(seen[1], off.float(), atol=1e-3)


def test_ddim_imposes_known_values_and_rejects_unknown_samplers():
    d = GaussianDiffusion.cosine(100).respaced(6)
    known, mask = _start_goal_known(2)
    out = d.sample(lambda xt, t, cond: 0.5 * xt, known.shape, {}, known=known, known_mask=mask,
                   generator=torch.Generator().manual_seed(0), sampler="ddim")
    assert torch.equal(out[:, 0], known[:, 0]) and torch.equal(out[:, -1], known[:, -1])
    with pytest.raises(ValueError, match="unknown sampler 'euler'"):
        d.sample(lambda xt, t, cond: xt, known.shape, {}, sampler="euler")


def test_classifier_free_guidance_combines_cond_and_uncond():
    def model(xt, t, cond):
        dropped = cond.get(TEXT_DROPPED, torch.zeros(len(xt), dtype=torch.bool))
        # conditional: the sample's own text value plus its x_t; unconditional: 1
        value = torch.where(dropped[:, None, None], torch.tensor(1.0), cond["text"][:, None, None] + xt)
        return value.expand_as(xt)

    guided = classifier_free(model, 2.5)
    xt, text = torch.zeros(2, 3, 1), torch.tensor([3.0, 5.0])
    out = guided(xt, torch.zeros(2, dtype=torch.long), {"text": text, "scalar": torch.tensor(7.0), "name": "x"})
    expected = 1.0 + 2.5 * (text - 1.0)
    torch.testing.assert_close(out, expected[:, None, None].expand(2, 3, 1))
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

    out = d.sample(model, (2, 4, 1), {}, x0_correction=blend, generator=torch.Generator().manual_seed(0))
    assert torch.equal(out, torch.zeros_like(out)) and len(calls) == 20 and calls[-1] == 0


def test_respacing_rejects_bad_step_counts():
    with pytest.raises(ValueError):
        respaced_timesteps(100, 0)


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
def test_one_step_denoises_pure_noise_at_the_last_step(sampler):
    assert respaced_timesteps(1000, 1).tolist() == [999]
    d = GaussianDiffusion.cosine(1000).respaced(1)
    seen = []

    def model(xt, t, cond):
        seen.append(int(t[0]))
        return torch.full_like(xt, 2.0)

    out = d.sample(model, (1, 3, 2), {}, generator=torch.Generator().manual_seed(0), sampler=sampler)
    assert seen == [999] and torch.equal(out, torch.full((1, 3, 2), 2.0))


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
    assert float(plain["total"]) == pytest.approx(4.0 * 2 / 8)
    assert float(weighted["total"]) == pytest.approx(10 * 4.0 * 2 / (6 + 10 * 2))
    # The split does not depend on the weight: the goal values are off by 2, the others exact.
    for terms in (plain, weighted):
        assert float(terms["x0_mse"]) == 0.0 and float(terms["known_mse"]) == pytest.approx(4.0)


def test_x0_penalty_is_added_on_the_models_prediction():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(2, 4, 3)
    valid = torch.ones(2, 4, dtype=torch.bool)
    prediction = torch.full((2, 4, 3), 0.5)
    seen = []

    def penalty(x0_hat):
        seen.append(x0_hat)
        return 7.0 * x0_hat.mean()

    plain = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid)["total"]
    penalised = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid,
                                        penalties=[X0Penalty("collision", 1.0, penalty)])
    assert torch.equal(seen[0], prediction)
    assert float(penalised["total"]) == pytest.approx(float(plain) + 3.5)
    assert float(penalised["collision"]) == pytest.approx(3.5)
    weighted = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid,
                                       penalties=[X0Penalty("collision", 2.0, penalty)])
    assert float(weighted["collision"]) == pytest.approx(3.5)  # reported unweighted
    assert float(weighted["total"]) == pytest.approx(float(plain) + 2.0 * 3.5)
    both = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid,
                                   penalties=[X0Penalty("foot_contact", 2.0, penalty),
                                              X0Penalty("penetration", 10.0, lambda x: x.sum())])
    assert list(both)[-3:] == ["foot_contact", "penetration", "total"]
    assert float(both["penetration"]) == pytest.approx(12.0)
    assert float(both["total"]) == pytest.approx(float(plain) + 2.0 * 3.5 + 10.0 * 12.0)


def test_a_signal_weighted_penalty_weighs_each_sample_by_its_share_of_signal():
    diffusion = GaussianDiffusion.cosine(10)
    x0, valid = torch.zeros(4, 3, 2), torch.ones(4, 3, dtype=torch.bool)
    generator = torch.Generator().manual_seed(3)
    t = torch.randint(0, 10, (4,), generator=torch.Generator().manual_seed(3))  # the loss's own draw
    per_sample = X0Penalty("penetration", 1.0, lambda x: torch.arange(1.0, 5.0), signal_weighted=True)
    terms = diffusion.training_loss(lambda x, t, c: x0, x0, {}, valid, generator, penalties=[per_sample])
    abar = torch.as_tensor(diffusion.alphas_cumprod, dtype=torch.float32)[t]
    assert float(terms["penetration"]) == pytest.approx(float((abar * torch.arange(1.0, 5.0)).mean()))
    assert float(terms["penetration"]) < float(torch.arange(1.0, 5.0).mean())


def test_velocity_loss_compares_frame_differences_of_valid_frames():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(1, 4, 1)
    valid = torch.tensor([[True, True, True, False]])
    prediction = torch.tensor([[[0.0], [1.0], [0.0], [50.0]]])  # jitters on valid frames, wild on padding
    plain = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid)
    with_velocity = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid, velocity_weight=3.0)
    assert float(plain["total"]) == pytest.approx(1 / 3)
    assert float(with_velocity["total"]) == pytest.approx(1 / 3 + 3.0 * (1 + 1) / 2)
    assert float(with_velocity["velocity"]) == pytest.approx((1 + 1) / 2)  # reported unweighted


def test_acceleration_loss_penalises_jitter_and_not_a_constant_velocity():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(1, 5, 1)
    valid = torch.tensor([[True, True, True, True, False]])
    steady = torch.tensor([[[0.0], [1.0], [2.0], [3.0], [-40.0]]])  # off by a constant velocity; wild on padding
    jitter = torch.tensor([[[0.0], [1.0], [0.0], [1.0], [40.0]]])
    terms = [diffusion.training_loss(lambda x, t, c: p, x0, {}, valid, acceleration_weight=2.0) for p in (steady, jitter)]
    assert float(terms[0]["acceleration"]) == 0.0
    # second differences -2 and 2 on the two fully valid triples
    assert float(terms[1]["acceleration"]) == pytest.approx(4.0)
    assert float(terms[1]["total"]) == pytest.approx(float(terms[1]["mse"]) + 2.0 * 4.0)
    assert float(difference_mse(jitter, x0, valid, 1)) == pytest.approx(1.0)


def _random_loss_case(seed: int) -> tuple[torch.Tensor, dict, torch.Tensor, list]:
    """Random clean motions, a start/goal known_mask, ragged valid frames, and a list that the
    returned denoiser fills with its predictions."""
    g = torch.Generator().manual_seed(seed)
    x0 = torch.randn(3, 7, 5, generator=g)
    valid = torch.arange(7)[None] < torch.tensor([[7], [5], [3]])
    mask = torch.zeros_like(x0)
    mask[:, 0] = 1
    mask[torch.arange(3), valid.sum(1) - 1] = 1
    return x0, {"known_mask": mask}, valid, []


def test_training_loss_total_is_the_old_single_formula_bit_for_bit():
    diffusion = GaussianDiffusion.cosine(50)
    x0, cond, valid, seen = _random_loss_case(0)
    scale = torch.tensor(1.3, requires_grad=True)

    def model(xt, t, c):
        seen.append(torch.tanh(xt) * scale + 0.1)
        return seen[-1]

    def penalty(x0_hat):
        return (x0_hat[..., 0] ** 2).mean()

    terms = diffusion.training_loss(model, x0, cond, valid, torch.Generator().manual_seed(1), known_weight=4.0,
                                    penalties=[X0Penalty("collision", 7.0, penalty)], velocity_weight=0.5)
    x0_hat = seen[0]
    # The loss before it was split into terms, verbatim (the trainer's penalty came pre-weighted).
    weight = valid.to(x0.dtype)[..., None] * (1.0 + (4.0 - 1.0) * cond["known_mask"])
    weight = weight.expand_as(x0)
    old = ((x0_hat - x0) ** 2 * weight).sum() / weight.sum().clamp(min=1.0)
    pairs = (valid[:, 1:] & valid[:, :-1]).to(x0.dtype)[..., None].expand_as(x0[:, 1:])
    error = (x0_hat.diff(dim=1) - x0.diff(dim=1)) ** 2
    old = old + 0.5 * (error * pairs).sum() / pairs.sum().clamp(min=1.0)
    old = old + 7.0 * penalty(x0_hat)
    assert torch.equal(terms["total"], old)
    assert terms["total"].requires_grad and not any(v.requires_grad for k, v in terms.items() if k != "total")
    # Each term on its own, by boolean selection.
    frames = valid[..., None].expand_as(x0)
    known = cond["known_mask"].bool() & frames
    free = ~cond["known_mask"].bool() & frames
    torch.testing.assert_close(terms["x0_mse"], ((x0_hat - x0)[free] ** 2).mean())
    torch.testing.assert_close(terms["known_mse"], ((x0_hat - x0)[known] ** 2).mean())
    torch.testing.assert_close(terms["mse"], (terms["x0_mse"] * free.sum() + 4.0 * terms["known_mse"] * known.sum())
                               / (free.sum() + 4.0 * known.sum()))
    both = (valid[:, 1:] & valid[:, :-1])[..., None].expand_as(error)
    torch.testing.assert_close(terms["velocity"], error[both].mean())
    torch.testing.assert_close(terms["collision"], penalty(x0_hat))
    torch.testing.assert_close(terms["total"], terms["mse"] + 0.5 * terms["velocity"] + 7.0 * terms["collision"])


def test_training_loss_keys_follow_the_settings():
    diffusion = GaussianDiffusion.cosine(10)
    x0, cond, valid, _ = _random_loss_case(2)
    model = lambda x, t, c: 0.5 * x
    penalty = lambda x0_hat: x0_hat.abs().mean()
    for velocity_weight, x0_penalty, acceleration_weight in ((0.0, None, 0.0), (2.0, None, 1.0), (0.0, penalty, 3.0),
                                                             (2.0, penalty, 0.0)):
        penalties = [X0Penalty("foot_contact", 1.0, x0_penalty)] if x0_penalty else []
        terms = diffusion.training_loss(model, x0, cond, valid, velocity_weight=velocity_weight, penalties=penalties,
                                        acceleration_weight=acceleration_weight)
        assert list(terms) == loss_terms(velocity_weight, [p.name for p in penalties], acceleration_weight)
        assert all(v.ndim == 0 for v in terms.values())
    assert loss_terms() == ["mse", "x0_mse", "known_mse", "total"]
    assert loss_terms(1.0, ["collision"], 2.0) == ["mse", "x0_mse", "known_mse", "velocity", "acceleration",
                                                   "collision", "total"]
    # Without a known_mask every valid value is free.
    terms = diffusion.training_loss(model, x0, {}, valid, torch.Generator().manual_seed(0))
    assert float(terms["known_mse"]) == 0.0 and torch.equal(terms["x0_mse"], terms["total"])


def test_channel_weight_scales_each_channel_in_the_optimised_mse_only():
    diffusion = GaussianDiffusion.cosine(10)
    x0 = torch.zeros(1, 2, 2)
    valid = torch.ones(1, 2, dtype=torch.bool)
    prediction = torch.tensor([[[1.0, 0.0], [1.0, 0.0]]])  # wrong in channel 0 only
    plain = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid)
    weighted = diffusion.training_loss(lambda x, t, c: prediction, x0, {}, valid, channel_weight=torch.tensor([3.0, 1.0]))
    assert float(plain["mse"]) == pytest.approx(0.5)
    assert float(weighted["mse"]) == pytest.approx(3.0 * 2 / (3.0 * 2 + 2))
    assert float(weighted["x0_mse"]) == float(plain["x0_mse"])  # diagnostics stay unweighted
