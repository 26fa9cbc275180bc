"""What every model shares: configs (`config`), the Gaussian diffusion process (`diffusion`),
the MDM-style denoiser (`denoiser`), the ControlNet pattern of branches on a frozen base
(`control`), text encoders (`text`), checkpoint files read weights-only (`checkpoint`), the
test-time guidance mechanism (`guidance`), goal errors (`goal_errors`), seeds (`seeds`), the
learning-rate schedule and EMA (`optim`) and batching helpers (`data`).

Imports nothing of `model` outside `model.core`.
"""
