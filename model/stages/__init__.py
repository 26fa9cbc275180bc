"""The trainable stages tied together: what each stage reads and builds (`registry`), the
training loop with EMA, checkpoints and DDP (`train`), and a stage rebuilt from its checkpoint
(`trained`).

The top of `model`: may import `model.core`, `model.nav`, `model.body`.
"""
