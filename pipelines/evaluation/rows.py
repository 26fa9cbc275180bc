"""The rows of the paper's Tables 1, 2 and 4 that `make eval` fills: which run folder each reads,
with which test-time guidance, and, for a checkpoint `make train` does not write, the
`train-stage` command that would produce it.

A row whose checkpoint (or whose guidance) is missing becomes an explicit "not run" row with the
reason and the command; adding a row is one line in `table_rows`. Table 4 repeats Table 1's
nav-scene row (its samples, not sampled again) as the paper's "Ours" beside the alternatives.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from pipelines.train import LEDGER, trained_batch_size

NAV_GROUND_TRUTH = "ground-truth-nav"
INTERACTION_GROUND_TRUTH = "ground-truth-interaction"
# Extra checkpoints of the comparison rows: trained from the nav stages' resolved configs with a
# flag, or (flag None) a stage `make train` does not train, from `make train`'s preset.
EXTRA_RUNS = {
    "nav-scene-single": ("nav-scene", "--scene-branch single"),
    "nav-scene-one-stage": ("nav-scene", "--one-stage"),
    "nav-base-no-known-relative": ("nav-base", "--no-known-relative"),
    "nav-body": ("nav-body", None),
}


@dataclass(frozen=True)
class Row:
    """One row of a table.

    Args:
        key: its name in tables.json and its samples folder under REPORTS/samples.
        label: its name in tables.md.
        kind: "nav" (trajectories sampled by `run` and lifted to bodies), "guide-lift" (the
            trajectories of row `lifts` lifted by OmniControl-style guidance,
            `lift --inpainting guide`, scored on the bodies' own pelvis), "nav-body" (whole
            bodies sampled by a nav-body `run`, scored on their own pelvis), "interaction", or a
            ground truth kind.
        run: the run folder under RUNS holding `last.pt` (None for ground truth).
        guided: with test-time guidance (nav: J_g + J_c; interaction: J_g + J_p).
        not_run: why the row has no numbers (None: it is run).
        lifts: a "guide-lift" row: the key of the navigation row whose trajectories it lifts.
        shares: the key of a row of another table whose samples and numbers it repeats (so that
            a table holds its reference row); it samples nothing itself.
    """

    key: str
    label: str
    kind: str
    run: str | None = None
    guided: bool = False
    not_run: str | None = None
    lifts: str | None = None
    shares: str | None = None

    @property
    def folder(self) -> str:
        """Its samples folder under REPORTS/samples: its own, or the shared row's."""
        return self.shares or self.key


def trained_preset(runs: Path) -> str | None:
    """The preset `make train` trained RUNS with (RUNS/stages.json), None without a ledger."""
    ledger = Path(runs) / LEDGER
    return json.loads(ledger.read_text())["settings"].get("preset") if ledger.is_file() else None


def train_command(runs: Path, data: Path, run: str) -> str:
    """The `train-stage` command that trains the extra checkpoint RUNS/`run` in one process as
    `make train` trained its stage (the stage's config, and the global batch of `make train`'s
    ledger where there is one: a stage's config.json holds one worker's share); a stage `make
    train` does not train (nav-body) from the preset of `make train`'s ledger (default small),
    on the frozen base `make train` wrote (RUNS/body-base)."""
    stage, flag = EXTRA_RUNS[run]
    if flag is None:
        return (f"python -m pipelines train-stage --stage {stage} --preset {trained_preset(Path(runs)) or 'small'} "
                f"--data {data} --out {runs}/{run}")
    command = f"python -m pipelines train-stage --config-file {runs}/{stage}/config.json {flag}"
    batch_size = trained_batch_size(Path(runs), stage)
    if batch_size is not None:
        command += f" --batch-size {batch_size}"
    return f"{command} --data {data} --out {runs}/{run}"


def _checkpoint_row(runs: Path, key: str, label: str, kind: str, run: str, guided: bool = False) -> Row:
    path = runs / run / "last.pt"
    return Row(key, label, kind, run, guided, None if path.is_file() else f"no checkpoint {path}")


def table_rows(runs: Path) -> dict[str, list[Row]]:
    """The rows of each table, in the paper's order, with what RUNS holds."""
    runs = Path(runs)
    nav = lambda key, label, run, guided=False: _checkpoint_row(runs, key, label, "nav", run, guided)  # noqa: E731
    body = lambda key, label, run, guided=False: _checkpoint_row(runs, key, label, "interaction", run, guided)  # noqa: E731
    return {
        "table1_navigation": [
            Row(NAV_GROUND_TRUTH, "Ground truth", NAV_GROUND_TRUTH),
            nav("nav-base", "Goal-conditioned base (nav-base)", "nav-base"),
            nav("nav-scene-single", "Single-branch map model (TRACE role)", "nav-scene-single"),
            nav("nav-scene-one-stage", "One-stage (branch and base from scratch)", "nav-scene-one-stage"),
            nav("nav-scene", "TeSMo navigation (nav-scene)", "nav-scene"),
            nav("nav-base-guided", "nav-base + guidance", "nav-base", True),
            nav("nav-scene-single-guided", "Single-branch map model + guidance", "nav-scene-single", True),
            nav("nav-scene-one-stage-guided", "One-stage + guidance", "nav-scene-one-stage", True),
            nav("nav-scene-guided", "TeSMo navigation + guidance", "nav-scene", True),
        ],
        "table2_interaction": [
            Row(INTERACTION_GROUND_TRUTH, "Ground truth", INTERACTION_GROUND_TRUTH),
            body("body-base", "Base (body-base)", "body-base"),
            body("body-object", "Object branch (body-object)", "body-object"),
            body("body-object-guided", "Object branch + guidance", "body-object", True),
        ],
        "table4_ablations": [
            nav("nav-base-no-known-relative", "nav-base, absolute frame index (--no-known-relative)",
                "nav-base-no-known-relative"),
            dataclasses.replace(nav("nav-scene-guide-lift", "Ours (OmniControl in-painting: lift --inpainting guide)",
                                    "nav-scene"), kind="guide-lift", lifts="nav-scene"),
            dataclasses.replace(nav("nav-body", "Ours (full-body rep: nav-body)", "nav-body"), kind="nav-body"),
            dataclasses.replace(nav("table4-nav-scene", "Ours (nav-scene, imposed lifting: Table 1's row)", "nav-scene"),
                                shares="nav-scene"),
        ],
    }
