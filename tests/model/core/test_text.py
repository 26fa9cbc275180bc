import pytest
import torch

from model.core.text import CachedTextEncoder, HashingTextEncoder, MiniLMTextEncoder, TextEncoder, build_text_encoder


@pytest.fixture(scope="module")
def minilm() -> MiniLMTextEncoder:
    return MiniLMTextEncoder()


def test_minilm_loads_offline_and_ranks_similar_sentences_closer(minilm, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    emb = minilm.encode(["a person walks forward", "someone walks straight ahead",
                         "a man is cooking pasta in a kitchen"])
    assert emb.shape == (3, 384) and minilm.dim == 384
    torch.testing.assert_close(emb.norm(dim=-1), torch.ones(3))
    assert emb[0] @ emb[1] > emb[0] @ emb[2] + 0.3


def test_minilm_batches_match_single_encoding(minilm):
    texts = ["a person walks in a circle", "a person runs"]
    together = minilm.encode(texts)
    apart = torch.cat([minilm.encode([t]) for t in texts])
    torch.testing.assert_close(together, apart, atol=1e-5, rtol=0)


class _Counting:
    dim = 4

    def __init__(self):
        self.seen: list[str] = []

    def encode(self, texts):
        self.seen += texts
        return torch.stack([torch.full((4,), float(len(t))) for t in texts])


def test_cache_encodes_each_unique_caption_once_and_persists(tmp_path):
    inner = _Counting()
    cached = CachedTextEncoder(inner, tmp_path / "cache.pt")
    out = cached.encode(["ab", "abc", "ab"])
    cached.encode(["abc"])
    assert sorted(inner.seen) == ["ab", "abc"]
    assert out[:, 0].tolist() == [2.0, 3.0, 2.0]
    cached.save()
    reloaded = CachedTextEncoder(_Counting(), tmp_path / "cache.pt")
    assert reloaded.encode(["abc"])[0, 0] == 3.0 and reloaded.encoder.seen == []


def test_hashing_encoder_is_deterministic_and_normalised():
    enc = HashingTextEncoder(64)
    a, b = enc.encode(["walk left", "walk left"]), enc.encode(["run right", "walk left"])
    assert isinstance(enc, TextEncoder)
    torch.testing.assert_close(a[0], b[1])
    torch.testing.assert_close(a.norm(dim=-1), torch.ones(2))


def test_build_text_encoder_specs(tmp_path):
    assert build_text_encoder("hash:32").dim == 32
    with pytest.raises(ValueError, match="clip"):
        build_text_encoder("clip")
    with pytest.raises(ValueError, match="unknown text encoder"):
        build_text_encoder("bert")
    with pytest.raises(FileNotFoundError, match="config.json"):
        build_text_encoder(f"clip:{tmp_path}")  # no weights in an empty folder


def test_clip_encoder_loads_a_local_folder(tmp_path):
    from transformers import AutoTokenizer, CLIPTextConfig, CLIPTextModelWithProjection

    from model.core.text import bundled_minilm_path

    # A tiny random CLIP text tower with a borrowed (BERT) tokenizer stands in for real weights.
    tokenizer = AutoTokenizer.from_pretrained(bundled_minilm_path(), local_files_only=True)
    tokenizer.save_pretrained(tmp_path)
    config = CLIPTextConfig(vocab_size=tokenizer.vocab_size, hidden_size=32, intermediate_size=64,
                            num_hidden_layers=1, num_attention_heads=2, projection_dim=16,
                            max_position_embeddings=64, eos_token_id=tokenizer.sep_token_id)
    CLIPTextModelWithProjection(config).save_pretrained(tmp_path)
    encoder = build_text_encoder(f"clip:{tmp_path}")
    emb = encoder.encode(["a person walks", "a person sits"])
    assert encoder.dim == 16 and emb.shape == (2, 16)
    torch.testing.assert_close(emb.norm(dim=-1), torch.ones(2))
