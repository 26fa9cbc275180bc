"""The command line, `python -m pipelines <command>` (`main`): one module per family of commands
(`data`, `models`, `generate`, `eval`, `view`) and the options generated from config dataclasses
(`options`). The only modules of the project that parse arguments."""
