"""What `make eval` writes: per-row means and 95% intervals over the sampling seeds, the tables
as Markdown in the paper's layout, and a top-down figure of navigation samples per method."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from model.nav.metrics import world_pelvis_xz  # noqa: E402

TITLES = {
    "table1_navigation": "Table 1: navigation (root trajectories; lifted bodies for FID, R-precision, diversity, skating)",
    "table2_interaction": "Table 2: interaction",
    "table4_ablations": "Table 4: ablations",
}
# Column order and the direction that is better (for the reader of tables.md).
COLUMNS = {
    "position_error_m": "goal pos. err. (m) ↓",
    "orientation_error_rad": "goal orient. err. (rad) ↓",
    "height_error_m": "goal height err. (m) ↓",
    "arrival_position_error_m": "arrival pos. err. (m) ↓",
    "collision_ratio": "collision ratio ↓",
    "mean_pelvis_distance_m": "pelvis off its path, largest (m)",
    "penetration_m": "penetration (m) ↓",
    "penetration_ratio": "penetration ratio ↓",
    "fid": "FID ↓",
    "r_precision_top3": "R-prec. top-3 ↑",
    "diversity": "diversity →",
    "foot_skating_ratio": "foot skating ↓",
    "off_skeleton_ratio": "off skeleton ↓",
    "implausible_any_ratio": "implausible ↓",
    "network_off_skeleton_ratio": "network: off skeleton",
    "network_implausible_any_ratio": "network: implausible",
}


def mean_interval(values: list[float]) -> dict:
    """Mean, 95% Student-t interval (None for one value) and the values."""
    values = [float(v) for v in values]
    mean = float(np.mean(values))
    if len(values) < 2:
        return {"mean": mean, "ci95": None, "per_seed": values}
    half = float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values)))
    return {"mean": mean, "ci95": [mean - half, mean + half], "per_seed": values}


def summarise_row(per_seed: list[dict[str, float]]) -> dict[str, dict]:
    """Metric name -> `mean_interval` over the seeds."""
    return {name: mean_interval([seed[name] for seed in per_seed]) for name in per_seed[0]}


def _cell(metric: dict | None) -> str:
    if metric is None:
        return "–"
    if metric["ci95"] is None:
        return f"{metric['mean']:.3f}"
    return f"{metric['mean']:.3f} ± {(metric['ci95'][1] - metric['ci95'][0]) / 2:.3f}"


def table_markdown(name: str, rows: list[dict]) -> str:
    """One table: a row per method (mean ± 95% half-interval), then what is behind each row."""
    present = [c for c in COLUMNS if any(c in r.get("metrics", {}) for r in rows)]
    headers = [COLUMNS[c] for c in present] or ["status"]
    lines = [f"## {TITLES[name]}", "", "| method | " + " | ".join(headers) + " |", "|---" * (len(headers) + 1) + "|"]
    notes = []
    for row in rows:
        if row["status"] == "run":
            cells = [_cell(row["metrics"].get(c)) for c in present]
            notes.append(f"- **{row['label']}**: {row['samples']} samples x seeds {row['seeds']}"
                         + (f"; checkpoint `{row['checkpoint']}`; per seed S: `{row['command']}`" if "command" in row
                            else "; stored ground truth"))
        else:
            cells = [f"not run: {row['reason']}"] + [""] * (len(headers) - 1)
            if "train_command" in row:
                notes.append(f"- **{row['label']}**: train it with `{row['train_command']}`")
        lines.append(f"| {row['label']} | " + " | ".join(cells) + " |")
    return "\n".join(lines + [""] + notes + [""])


def write_tables(path: Path, result: dict) -> Path:
    """REPORTS/tables.md of a `run_eval` result."""
    cfg = result["config"]
    head = [
        "# Evaluation (paper Tables 1, 2, 4)", "",
        f"`{result['command']}`", "",
        f"Split `{cfg['split']}`, {cfg['seeds']} sampling seeds, {cfg['sample_steps']} respaced denoising steps; "
        f"each cell is the mean ± the 95% Student-t half-interval over the seeds. Guidance: navigation "
        f"J_g {cfg['nav_goal_weight']}, J_c {cfg['collision_weight']}; interaction J_g "
        f"{cfg['interaction_goal_weight']}, J_p {cfg['penetration_weight']}. FID, R-precision and diversity come "
        f"from the text-motion evaluator `{result['evaluator']}`; the ground truth's FID is between two random "
        f"halves of it (sanity: near 0). Goal errors of navigation rows are the paper's (last frame of the "
        f"model's x0); 'arrival' is the goal frame extrapolated from the two frames before it.", "",
    ]
    sanity = ["## Sanity", ""] + [f"- {name}: {values}" for name, values in result["sanity"].items()] + [""]
    body = [table_markdown(name, rows) for name, rows in result["tables"].items()]
    Path(path).write_text("\n".join(head + body + sanity + [f"Wall seconds: {result['wall_seconds']}", ""]))
    return Path(path)


def write_figures(folder: Path, split, rows, cache, pairs: int) -> list[Path]:
    """REPORTS/figures/topdown.png: the first `pairs` pairs' walkable floor (grey), ground truth
    (black) and seed 0 of each run navigation row, in the room's world frame."""
    folder.mkdir(parents=True, exist_ok=True)
    run_rows = [r for r in rows if r.kind == "nav" and r.not_run is None]
    samples = {r.key: split.read_samples(cache.path(r, 0))[0] for r in run_rows}
    truth = split.ground_truth()
    ids = list(samples[run_rows[0].key])[:pairs] if run_rows else list(truth)[:pairs]
    fig, axes = plt.subplots(1, len(ids), figsize=(4 * len(ids), 4), squeeze=False)
    p = split.dataset.pairs
    for ax, sid in zip(axes[0], ids):
        i = split.index[sid]
        room = split.rooms[p.room_keys[i]]
        width, height = room.size_xz
        ax.imshow(room.walkable.numpy(), cmap="Greys_r", vmin=-1, vmax=1.5, origin="lower",
                  extent=(room.origin_x, room.origin_x + width, room.origin_z, room.origin_z + height))
        for label, roots, style in [("ground truth", truth, {"color": "black", "lw": 2})] + \
                [(r.label, samples[r.key], {}) for r in run_rows]:
            xz = world_pelvis_xz(roots[sid], p.canonical_to_world[i])
            ax.plot(xz[:, 0], xz[:, 1], label=label, **style)
        ax.set_title("\n".join(textwrap.wrap(sid, 36)), fontsize=7)  # pair ids are long: wrap, not overlap
        ax.set_aspect("equal")
    axes[0][0].legend(fontsize=6, loc="best")
    out = folder / "topdown.png"
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [out]
