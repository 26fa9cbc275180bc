"""The text-motion evaluator (the role of Guo et al.'s T2M evaluator): the contrastive pair of
encoders (`net`), its training on both datasets (`train`) and the text-to-motion metrics on its
embeddings (`metrics`: FID, R-precision, diversity, multimodality).

Imports `model.core` and `model.body.data` (the motions it embeds).
"""
