"""The evaluator's networks, config round trip and loading."""

import numpy as np
import pytest
import torch

from model.core.checkpoint import save_checkpoint
from model.core.text import HashingTextEncoder
from model.evaluator.net import (
    EvaluatorConfig,
    EvaluatorNet,
    EvaluatorNetConfig,
    TextMotionEvaluator,
    load_evaluator,
    padded_batch,
)


def _tiny() -> EvaluatorConfig:
    return EvaluatorConfig(EvaluatorNetConfig(latent_dim=8, model_dim=16, num_layers=1, num_heads=2, ff_dim=32,
                                              text_hidden=16, max_frames=40), text_encoder="hash:32", text_dim=32)


def _evaluator(seed: int = 0) -> TextMotionEvaluator:
    torch.manual_seed(seed)
    mean, std = torch.randn(263), torch.rand(263) + 0.5
    return TextMotionEvaluator(EvaluatorNet(_tiny(), mean, std), _tiny(), HashingTextEncoder(32), batch_size=2)


def test_a_motion_embeds_the_same_alone_and_padded_beside_longer_ones():
    rng = np.random.default_rng(0)
    motions = [rng.normal(size=(n, 263)).astype(np.float32) for n in (13, 40, 7)]
    evaluator = _evaluator()
    together = evaluator.embed_motions(motions)
    alone = np.concatenate([evaluator.embed_motions([m]) for m in motions])
    np.testing.assert_allclose(together, alone, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(together, axis=1), 1.0, atol=1e-5)
    assert not np.allclose(together[0], together[2])


def test_embed_pairs_motions_with_texts_and_refuses_bad_shapes():
    evaluator = _evaluator()
    motion, text = evaluator.embed([(np.zeros((9, 263)), "a person walks"), (np.ones((9, 263)), "a person sits")])
    assert motion.shape == text.shape == (2, 8)
    np.testing.assert_allclose(text[0], evaluator.embed_texts(["a person walks"])[0], atol=1e-6)
    with pytest.raises(ValueError, match=r"motion 1: features of shape \(9, 5\)"):
        padded_batch([np.zeros((9, 263)), np.zeros((9, 5))])
    with pytest.raises(ValueError, match="at most 40"):
        evaluator.embed_motions([np.zeros((41, 263))])


def test_config_round_trips_and_refuses_unknown_keys():
    cfg = _tiny()
    assert EvaluatorConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(TypeError, match="wings"):
        EvaluatorConfig.from_dict({**cfg.to_dict(), "wings": 2})


def test_load_evaluator_refuses_another_checkpoint(tmp_path):
    save_checkpoint(tmp_path / "last.pt", {"config": {}, "step": 0})
    with pytest.raises(ValueError, match="not a text-motion evaluator"):
        load_evaluator(tmp_path)
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        load_evaluator(tmp_path / "nothing")
