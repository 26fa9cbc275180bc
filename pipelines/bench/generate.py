"""Benchmark of `generate` on trained runs (`python -m pipelines bench-generate`): seconds per
motion with model loading apart, and the report's metrics, at each respaced step count, on two
room sets with the same seats, starts and seeds at every step count:

- `default`: the first `motions` rooms (house files of the build's 3D-FRONT sources in name
  order) whose seat `generate` accepts (a seat, a free approach, a start within reach), one
  motion each; the refused ones are counted.
- `heldout`: rooms no build or tuning reads (`loco3dfront.heldout`: hand-made layouts, furniture
  of other shapes with loose parts and holes, a seat type the SAMP augmentation never fits), up
  to `per_room` seats each that `generate` accepts.

- `plans`: the first `motions` of the rooms `default` takes from that have two seats, each with
  a plan (`generate --plan`): sit on the seat `auto` picks, stand up, walk to another seat of
  the room, sit on it; the rooms without a second seat that the plan accepts are counted.

Each set's summary holds what the acceptance reads: walking collision (the pelvis off the floor
map's free cells; the body inside the room's meshes), the interaction's frames with a body point
more than 3 cm inside the target seat, the share of runs seated on it and of smooth joins; the
plans' summary every join smooth, every seat reached, the walks' collision and the seconds of
each kind of step.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from loco3dfront.front import read_house
from loco3dfront.heldout import write_heldout
from loco3dfront.heldout.houses import SUMMARY_NAME
from loco3dfront.procedural.dataset import FRONT_DIR, FUTURE_DIR
from model.core.diffusion import Sampler
from pipelines.checks import UsageError
from pipelines.generation.run import (
    GenerateConfig,
    check_checkpoints,
    check_inputs,
    generate,
    load_models,
    stage_checkpoints,
)
from pipelines.generation.scene import is_seating

NAV_TEXT = "a person walks to the chair"
INTERACT_TEXT = "a person sits down on the chair"
ROOM_SETS = ("default", "heldout", "plans")
CONTACT_SHEET, TOPDOWN = "contact_sheet.png", "topdown.png"


def _accepted(cfg: GenerateConfig) -> bool:
    try:
        check_inputs(cfg)
    except UsageError:
        return False
    return True


def _seat_configs(runs: Path, front: Path, future: Path, per_room: int | None = None,
                  rooms: int | None = None) -> tuple[list[GenerateConfig], int]:
    """Configs (no output folder yet) of the seats `generate` accepts in the houses of `front`
    (name order): with `per_room` None, one motion per room at the seat `auto` picks, for the
    first `rooms` rooms; else up to `per_room` seats of every room, each targeted by its
    instance id. Also how many rooms (or seats) with seating it refused."""
    accepted, refused = [], 0
    for house in sorted(Path(front).glob("*.json")):
        for room in read_house(house, future).rooms:
            if rooms is not None and len(accepted) == rooms:
                return accepted, refused
            seats = [item.instance_id for item in room.furniture if is_seating(item)]
            if not seats:
                continue
            targets = ["auto"] if per_room is None else seats
            taken = 0
            for target in targets:
                cfg = GenerateConfig(runs, house, future, room.room_id, Path("unused"), NAV_TEXT, INTERACT_TEXT,
                                     target=target, video=False)
                if not _accepted(cfg):
                    refused += 1
                    continue
                accepted.append(cfg)
                taken += 1
                if per_room is not None and taken == per_room:
                    break
    return accepted, refused


def _plan_configs(runs: Path, front: Path, future: Path, rooms: int, folder: Path,
                  skip: int = 0) -> tuple[list[GenerateConfig], int]:
    """Configs of a two-seat plan in each of the first `rooms` rooms after `skip` of those the
    `default` set takes from (their plan files written to `folder`): the seat `auto` picks,
    stand up, walk to the first other seat (instance order) that the plan accepts, sit; and how
    many rooms on the way had no such second seat."""
    singles, _ = _seat_configs(runs, front, future, rooms=3 * (rooms + skip))
    accepted, refused = [], 0
    for index, single in enumerate(singles):
        if len(accepted) == rooms + skip:
            break
        _, legs = check_inputs(single)
        first = legs[-1].scene.chair.instance_id
        room = legs[0].scene.room
        for second in (item.instance_id for item in room.furniture if is_seating(item)):
            if second == first:
                continue
            plan = Path(folder) / f"plan_{index}_{second.replace('/', '-')}.json"
            plan.parent.mkdir(parents=True, exist_ok=True)
            plan.write_text(json.dumps([{"sit": first}, {"stand_up": True}, {"walk_to": second}, {"sit": second}]))
            cfg = GenerateConfig(**{**vars(single), "target": "auto", "plan": plan})
            if _accepted(cfg):
                accepted.append(cfg)
                break
        else:
            refused += 1
    return accepted[skip:], refused


def plan_summary(rows: list[dict]) -> dict[str, float]:
    """What the acceptance of plans reads from a set's runs (each a report's plan summary, its
    steps' kinds and seconds)."""
    plans = [row["plan"] for row in rows]
    kinds: dict[str, list[float]] = {}
    for row in rows:
        for step in row["steps"]:
            kinds.setdefault(step["kind"], []).append(sum(step["seconds"].values()))
    return {
        "runs": len(rows), "rooms": len({row["room"] for row in rows}),
        "all_joins_smooth_rate": float(np.mean([p["joins_smooth"] for p in plans])),
        "smooth_join_rate": float(sum(p["smooth_joins"] for p in plans) / max(sum(p["joins"] for p in plans), 1)),
        "seats_reached_rate": float(sum(p["seats_reached"] for p in plans) / max(sum(p["seats"] for p in plans), 1)),
        "seated_on_target_rate": float(sum(p["seated_on_target"] for p in plans) / max(sum(p["seats"] for p in plans), 1)),
        "walking_collision_ratio_max": float(max(p["walking_collision_ratio_max"] for p in plans)),
        "walking_body_in_furniture_ratio_max": float(max(p["walking_body_in_furniture_ratio_max"] for p in plans)),
        "last_pelvis_step_m_max": float(max(p["last_pelvis_step_m_max"] for p in plans)),
        "interaction_pelvis_off_floor_ratio_max": float(max(p["interaction_pelvis_off_floor_ratio_max"] for p in plans)),
        "seconds_per_step_mean": {kind: float(np.mean(values)) for kind, values in kinds.items()},
        "seconds_per_plan_mean": float(np.mean([row["seconds"] for row in rows])),
    }


def heldout_folder(folder: Path) -> tuple[Path, Path]:
    """The held-out houses' (3D-FRONT, 3D-FUTURE-model) folders under `folder`, written first
    when `folder` has none."""
    folder = Path(folder)
    if not (folder / SUMMARY_NAME).is_file():
        write_heldout(folder)
    return folder / FRONT_DIR, folder / FUTURE_DIR


def _numbers(tree: dict, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a nested report dict, keys joined by dots (booleans as 0/1)."""
    flat: dict[str, float] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_numbers(value, f"{name}."))
        elif isinstance(value, (bool, int, float)):
            flat[name] = float(value)
    return flat


def acceptance_summary(rows: list[dict]) -> dict[str, float]:
    """What the acceptance reads from a set's runs (each a flattened report row)."""
    def column(key: str) -> np.ndarray:
        return np.array([row[key] for row in rows], float)

    # The video is drawn only where the bench copies the contact sheets: not part of the motion's seconds.
    video = np.array([row.get("seconds.video", 0.0) for row in rows], float)
    walking = column("metrics.navigation.collision_ratio")
    body = column("metrics.navigation.body_in_furniture.ratio")
    seat = column("metrics.interaction.penetration_ratio")
    return {
        "runs": len(rows), "rooms": len({row["room"] for row in rows}),
        "walking_collision_ratio_mean": float(walking.mean()), "walking_collision_ratio_max": float(walking.max()),
        "walking_body_in_furniture_ratio_mean": float(body.mean()),
        "walking_body_in_furniture_ratio_max": float(body.max()),
        "seat_inside_3cm_ratio_mean": float(seat.mean()), "seat_inside_3cm_ratio_max": float(seat.max()),
        "seated_on_target_rate": float(column("metrics.interaction.seated_on_target").mean()),
        "interaction_pelvis_off_floor_ratio_max": float(column("metrics.interaction.pelvis_off_floor_ratio").max()),
        "smooth_join_rate": float(column("metrics.joins.navigation_to_interaction.smooth").mean()),
        "arrival_error_m_mean": float(column("metrics.navigation.arrival_error_m").mean()),
        "seconds_per_motion_mean": float((column("seconds.total_without_model_loading") - video).mean()),
        "seconds_per_motion_max": float((column("seconds.total_without_model_loading") - video).max()),
        "video_seconds_mean": float(video.mean()),
    }


def bench_generate(runs: Path, front: Path, future: Path, motions: int = 3,
                   step_counts: tuple[int, ...] = (1000, 50), seed: int = 0,
                   room_sets: tuple[str, ...] = ROOM_SETS, heldout: Path | None = None,
                   per_room: int = 3, sheets: Path | None = None, samplers: tuple[Sampler, ...] = ("ddim",),
                   threads: int | None = None) -> dict:
    """Per room set, sampler and step count (entries `<sampler>_<steps>_steps`): each motion's
    seconds and metrics, their means and the acceptance summary. `heldout`: the held-out
    houses' folder (written there when missing; a temporary one when None). `sheets`: where the
    contact sheets of the last sampler and step count's runs are copied, as
    `<set>_<room>_<target>.png` (None: no video, no sheets). `threads`: torch's CPU threads of
    every run (None: torch's default, all cores)."""
    checkpoints = stage_checkpoints(Path(runs))  # first: a missing or refused run is not a refused room
    check_checkpoints(checkpoints)
    start = time.perf_counter()
    models = load_models(checkpoints)
    result: dict = {"runs": str(runs), "seed": seed, "model_loading_s": time.perf_counter() - start, "sets": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in room_sets:
            if name == "default":
                configs, refused = _seat_configs(runs, front, future, rooms=motions)
            elif name == "plans":
                configs, refused = _plan_configs(runs, front, future, motions, Path(tmp) / "plans")
            else:
                configs, refused = _seat_configs(runs, *heldout_folder(heldout or Path(tmp) / "heldout"), per_room=per_room)
            if not configs:
                raise UsageError(f"room set {name}: no room with a seat that generate accepts")
            entry: dict = {"motions": len(configs), "refused": refused,
                           "targets": [f"{c.room}:{c.target if c.plan is None else c.plan.stem}" for c in configs]}
            for sampler, steps in [(sampler, steps) for sampler in samplers for steps in step_counts]:
                key = f"{sampler}_{steps}_steps"
                video = sheets is not None and (sampler, steps) == (samplers[-1], step_counts[-1])
                rows = []
                for index, base in enumerate(configs):
                    cfg = GenerateConfig(**{**vars(base), "steps": steps, "sampler": sampler, "seed": seed,
                                            "video": video, "threads": threads, "out": Path(tmp) / f"{name}_{key}_{index}"})
                    report = generate(cfg, load=lambda _: models)
                    if cfg.plan is not None:
                        rows.append({"room": cfg.room, "target": "+".join(report["inputs"]["chairs"]),
                                     "num_frames": report["num_frames"], "plan": report["metrics"]["plan"],
                                     "joins": report["metrics"]["joins"],
                                     "steps": [{k: s[k] for k in ("kind", "frame_range", "seconds")}
                                               for s in report["steps"]],
                                     "seconds": report["seconds"]["total_without_model_loading"]})
                    else:
                        rows.append({"room": cfg.room, "target": report["inputs"]["chair"],
                                     "num_frames": report["num_frames"],
                                     **_numbers({"seconds": report["seconds"], "metrics": report["metrics"]})})
                    if video:
                        sheet = Path(sheets) / f"{name}_{cfg.room}_{rows[-1]['target'].replace('/', '-')}.png"
                        sheet.parent.mkdir(parents=True, exist_ok=True)
                        shutil.copyfile(cfg.out / CONTACT_SHEET, sheet)
                        if cfg.plan is not None:
                            shutil.copyfile(cfg.out / TOPDOWN, sheet.with_name(f"{sheet.stem}_topdown.png"))
                if name == "plans":
                    entry[key] = {"summary": plan_summary(rows), "per_motion": rows}
                    continue
                keys = [k for k in rows[0] if k not in ("room", "target", "num_frames") and all(k in r for r in rows)]
                entry[key] = {"summary": acceptance_summary(rows),
                                           "mean": {k: float(np.mean([r[k] for r in rows])) for k in keys},
                                           "per_motion": rows}
            result["sets"][name] = entry
    return result
