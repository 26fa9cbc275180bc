"""`python -m pipelines generate`: a room, a seat and two sentences -> one whole-body motion in
the room's world frame that walks to the seat and sits on it.

Stages: navigation (nav-scene root trajectory from the start to a goal in front of the seat,
guided by J_g and J_c and optionally blended towards the route), lifting (body-base in-paints
the body along it), interaction (body-object, or body-base, from the last lifted pose to the
seated pelvis, guided by J_g and J_p); the interaction starts on the lifted frame `join_frames`
before the walk's end and fades in over the walk's last frames (`model.body.crossfade`), then
lasts `interaction_frames` more, so the joined motion has `N_nav + interaction_frames - 1` frames.

With `--plan PLAN.json` the person carries on: sits, stands up, walks on and sits again
(`pipelines.generation.plan`); every segment starts from the last frame of the one before (a sit
after a walk from the frame its crossfade starts on; `pipelines.generation.segments`), and report.json gives each segment (`steps`: kind, text,
plan step, frame range, seconds, metrics) and each join.

Output folder (read by `python -m pipelines view`):

    motion.npy         (N, 22, 3) float32 joints, HumanML3D order, world frame (metres, y up)
    features.npy       (N, 263) float32 HumanML3D features of the stages, joined
    motion.bvh         the joints through the SMPL-skeleton BVH writer (20 fps)
    topdown.png        floor map, furniture, route, trajectory coloured by time, seat, start
    motion.mp4         3-D view of the skeleton among the furniture (H.264 yuv420p, 640 px, 20 fps)
    contact_sheet.png  6 frames of that view, evenly spaced, first and last included (3 x 2)
    report.json        inputs, seed, seconds per stage (model_loading apart), frame ranges,
                       metrics, the segments (`steps`), the folder's files by name
    config.json        the resolved GenerateConfig

motion.mp4 and contact_sheet.png are written unless `video` is off (`--no-video`).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from contract.atomic import atomic_write_json
from model.core.checkpoint import TrainedModel
from model.core.config import LIFT_FOOT_PLANTING
from model.core.diffusion import Sampler
from model.core.text import build_text_encoder
from model.nav.paths import FPS
from pipelines.checks import UsageError, input_checkpoint, input_file, positive
from pipelines.generation.outputs import join_check, sit_metrics, stand_up_metrics, walk_metrics, write_outputs, write_video
from pipelines.generation.plan import Leg, plan_legs, read_plan, single_legs, standing_pose, walk_scene
from pipelines.generation.scene import Scene, prepare_scene, room_grid
from pipelines.generation.segments import BodyState, Segment, interact, walk
from model.stages.trained import model_from_checkpoint

NAV_STAGES = ("nav-scene", "nav-base")
MAX_NAV_FRAMES = 196  # the navigation models' longest walk (9.8 s at 20 fps)
INTERACTION_STAGES = ("body-object", "body-base")


@dataclass
class GenerateConfig:
    """One generated motion.

    Args:
        runs: the folder `make train` wrote (nav-scene or nav-base, body-base, body-object).
        front: the 3D-FRONT house JSON.
        future: the 3D-FUTURE-model folder.
        room: room id `<house stem>_<room instanceid>`.
        target: the seat's room-child `instanceid` (e.g. furniture/3), or auto (the nearest seat).
        start: X,Z,YAW (metres, metres, degrees; yaw 0 faces +z) or auto (far from the seat).
        nav_goal: the navigation goal X,Z,YAW, or auto (free floor in front of the seat).
        sit_pose: the seated pelvis X,Y,Z,YAW (world metres, degrees), or auto (from the seat).
        nav_text: the walking instruction (with --plan: of the walks whose step gives none).
        interact_text: the sitting instruction (with --plan: of the sit steps that give none).
        out: output folder.
        plan: a JSON plan of steps (sit, stand_up, walk_to; `pipelines.generation.plan`) instead of
            one walk and one sit; --target, --nav-goal, --sit-pose and --path stay as they are.
        steps: respaced denoising steps of every stage. 10 with DDIM: on the 3 bench rooms
            1.5 s per motion (2 cores, video apart) against 2.6 s for DDPM at 20 and 6.0 at 50,
            joins smooth 3/3 (DDPM 20: 3/3, 50: 2/3), arrival 0.014 m and walking collision 0 as
            at 50, seat frames 0.49 against 0.66 at DDPM 50; on 8 procedural rooms no bench
            uses, joins smooth 6/8 against 8/8 for DDPM at 20 (docs/results.md).
        sampler: ddim (eta 0) or ddpm (ancestral) steps of every stage
            (`model.core.diffusion.GaussianDiffusion.sample_with_prediction`).
        seed: global seed of the noise.
        path: astar (a shortest route with clearance) or a CSV of x,z points.
        blend: trajectory blending s (1: the model alone, 0: the route). On 8 procedural rooms
            (not the bench's), with the `make train` runs of f7c2d75: the model alone walked the
            pelvis off the free floor on 4.1% of the frames (up to 26%), 0.3 on 1.3% (up to 11%,
            a corner cut where the even pace of "time" pulled it across), 0.1 "pace" on none,
            the arrival error 0.015 m against 0.045.
        blend_to: what each frame is blended towards: the route's point of the same frame ("time",
            the paper's: the route's even pace too) or the route's point as far along it as the
            frame is along the model's own path ("pace": the model keeps its own pace).
        margin: clearance (m) kept from furniture by the route, the start and the goal. On the
            same 8 rooms the whole body was inside furniture on 0.97% of the walking frames at
            0.3 m (an arm's swing into a cabinet beside the route), 0.26% at 0.4.
        interaction_frames: frames of the sitting-down stage (after its crossfade with the walk).
        join_frames: frames before a walk's end at which the sitting down after it starts, its
            first frames fading in over the walk's last ones (`model.body.crossfade`; 0: it
            starts from the walk's last frame). The interaction model moves from a walking pose
            to its own within a few frames (the pelvis 0.1-0.2 m a frame, the wrists 0.2-0.3):
            on the 12 held-out runs smooth joins 3/12 at 0, 5/12 at 10, 8/12 at 20, 5/12 at 30,
            seat frames > 3 cm 0.19, 0.10, 0.06, 0.11 (docs/results.md).
        stand_up_frames: frames of standing up (a plan's stand_up; the SAMP augmentation's
            stand-up segments last 56-163 frames, a median of 87).
        nav_goal_weight: J_g on the navigation (0: off).
        collision_weight: J_c on the navigation (0: off).
        clearance: the clearance (m) from the floor map's blocked cells that J_c keeps the pelvis
            at (0: the paper's J_c, which only keeps it on the walkable floor).
        furniture_weight: J_p of the walking body against the furniture beside the route, a step
            on the lifted x0's pose in metres at every step (0: off): arms and legs kept out of
            the cabinets and tables the walk passes.
        interaction_goal_weight: J_g on the interaction (0: off; the paper's 1000 overshoots with
            these models: the arrival error of 8 test rows went from 0.21 to 1.42 m, 100 gave 0.17 m).
        penetration_weight: J_p on the interaction, a step on its predicted x0 in metres
            (`model.core.guidance.x0_descent`; 0: off).
        feet_weight: the feet brought down onto the floor over the last 10 frames of standing up
            (a plan's stand_up), a step on the predicted x0 in metres like J_p (0: off). On 8
            two-seat plans in procedural rooms that no bench uses: smooth joins 24/32 at 0 and
            30, 30/32 at 100, 28/32 at 300; the highest foot joint at the end of standing up
            0.60 m above the floor at 0, 0.28 at 100; the body in the seat while standing up on
            0.29 of its frames at 0, 0.40 at 100.
        foot_planting: stiffness of the foot planting of the lifting (`model.body.foot_planting`; 0: off).
        known_blend: frames over which the interaction's misses of its imposed start pose and
            goal pelvis are faded into the frames around them (`model.body.known_blend`; 0: off).
        guidance_scale: classifier-free guidance (None: each checkpoint's).
        video: write the 3-D animation motion.mp4 and the contact sheet contact_sheet.png (6 frames).
        threads: torch CPU threads (None: torch's default).
    """

    runs: Path
    front: Path
    future: Path
    room: str
    out: Path
    nav_text: str = ""
    interact_text: str = ""
    plan: Path | None = None
    target: str = "auto"
    start: str = "auto"
    nav_goal: str = "auto"
    sit_pose: str = "auto"
    steps: int = 10
    sampler: Sampler = "ddim"
    seed: int = 0
    path: str = "astar"
    blend: float = 0.1
    blend_to: Literal["time", "pace"] = "pace"
    margin: float = 0.4
    interaction_frames: int = 120
    join_frames: int = 20
    stand_up_frames: int = 90
    nav_goal_weight: float = 30.0
    collision_weight: float = 1000.0
    clearance: float = 0.0
    furniture_weight: float = 0.0
    interaction_goal_weight: float = 100.0
    penetration_weight: float = 1.0
    feet_weight: float = 100.0
    foot_planting: float = LIFT_FOOT_PLANTING
    known_blend: int = 10
    guidance_scale: float | None = None
    video: bool = True
    threads: int | None = None


def _checkpoint(runs: Path, stages: tuple[str, ...]) -> Path:
    for stage in stages:
        if (runs / stage / "last.pt").is_file():
            return runs / stage / "last.pt"
    raise UsageError(f"--runs {runs}: no {' or '.join(f'{s}/last.pt' for s in stages)}")


def stage_checkpoints(runs: Path) -> dict[str, Path]:
    """The checkpoint of each stage of `generate` in RUNS, or a `UsageError` naming what is missing."""
    return {"navigation": _checkpoint(runs, NAV_STAGES), "lifting": _checkpoint(runs, ("body-base",)),
            "interaction": _checkpoint(runs, INTERACTION_STAGES)}


@functools.lru_cache(maxsize=8)
def _check_checkpoint(path: Path, version: tuple[int, int]) -> None:
    input_checkpoint("--runs", path, (path.parent.name,))


def check_checkpoints(checkpoints: dict[str, Path]) -> None:
    """Each checkpoint loads safely and is of its folder's stage (`input_checkpoint`), or a
    `UsageError`; checked once per version (mtime, size) of a file, as batch rows share runs."""
    for path in checkpoints.values():
        _check_checkpoint(path, (path.stat().st_mtime_ns, path.stat().st_size))


def check_inputs(cfg: GenerateConfig) -> tuple[dict[str, Path], list[Leg]]:
    """The checkpoints and the legs of `cfg` (one walk and one sit, or its plan's), or a
    `UsageError` before any model loads."""
    input_file("--front", cfg.front, "3D-FRONT house JSON")
    if not Path(cfg.future).is_dir():
        raise UsageError(f"--future {cfg.future}: no such folder (3D-FUTURE-model)")
    if cfg.steps <= 0 or cfg.interaction_frames < 2 or cfg.stand_up_frames < 2:
        raise UsageError("--steps must be > 0, --interaction-frames and --stand-up-frames >= 2")
    if not 0.0 <= cfg.blend <= 1.0:
        raise UsageError(f"--blend {cfg.blend}: must be in [0, 1]")
    for name in ("nav_goal_weight", "collision_weight", "clearance", "furniture_weight", "interaction_goal_weight",
                 "penetration_weight", "feet_weight", "foot_planting", "known_blend", "join_frames"):
        positive(f"--{name.replace('_', '-')}", getattr(cfg, name), allow_zero=True)
    checkpoints = stage_checkpoints(cfg.runs)
    version = Path(cfg.front).stat().st_mtime_ns
    if cfg.plan is None:
        legs = single_legs(_scene(cfg.front, cfg.future, cfg.room, cfg.target, cfg.start, cfg.nav_text,
                                  cfg.interact_text, cfg.path, cfg.margin, cfg.nav_goal, cfg.sit_pose, version),
                           cfg.nav_text, cfg.interact_text)
    else:
        given = [f"--{k.replace('_', '-')}" for k in ("target", "nav_goal", "sit_pose", "path")
                 if getattr(cfg, k) != GenerateConfig.__dataclass_fields__[k].default]
        if given:
            raise UsageError(f"--plan {cfg.plan}: {', '.join(given)} belong to a single walk and sit; "
                             "the plan's steps name the seats and poses")
        input_file("--plan", cfg.plan, "JSON plan")
        legs = _plan(cfg.plan, cfg.front, cfg.future, cfg.room, cfg.start, cfg.nav_text, cfg.interact_text,
                     cfg.margin, version, Path(cfg.plan).stat().st_mtime_ns)
    check_checkpoints(checkpoints)  # weights only: nothing in them runs, and no model is built yet
    return checkpoints, legs


@functools.lru_cache(maxsize=16)
def _scene(front: Path, future: Path, room: str, target: str, start: str, nav_text: str, interact_text: str,
           path: str, margin: float, nav_goal: str, sit_pose: str, version: int) -> Scene:
    """`prepare_scene`, once per process for the same request and house file version: a batch
    or a benchmark checks every row first, then generates it."""
    return prepare_scene(front, future, room, target, start, nav_text, interact_text, path, margin, MAX_NAV_FRAMES,
                         nav_goal, sit_pose)


@functools.lru_cache(maxsize=16)
def _plan(plan: Path, front: Path, future: Path, room: str, start: str, nav_text: str, interact_text: str,
          margin: float, version: int, plan_version: int) -> list[Leg]:
    """The legs of a plan file (`plan_legs`), once per process per version of both files."""
    steps = read_plan(plan, nav_text, interact_text)
    return plan_legs(steps, *room_grid(front, future, room), future, start, margin, MAX_NAV_FRAMES, plan)


Models = tuple[dict[str, TrainedModel], dict]


def load_models(checkpoints: dict[str, Path]) -> Models:
    """The trained model and the text encoder of each stage (name -> checkpoint)."""
    models = {name: model_from_checkpoint(path) for name, path in checkpoints.items()}
    return models, {name: build_text_encoder(m.config.text_encoder) for name, m in models.items()}


class _Clock:
    """Seconds per stage, summed over the legs, and per leg."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.leg: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        took = round(now - self._last, 3)
        self.seconds[name] = round(self.seconds.get(name, 0.0) + took, 3)
        self.leg[name] = round(self.leg.get(name, 0.0) + took, 3)
        self._last = now

    def take_leg(self) -> dict[str, float]:
        leg, self.leg = self.leg, {}
        return leg


def _run_leg(cfg: GenerateConfig, leg: Leg, models: dict[str, TrainedModel], encoders: dict, state: BodyState | None,
             lap: Callable[[str], None], lead_in: np.ndarray | None = None) -> tuple[Segment, dict]:
    """One leg from `state` (None: the start of the motion) and its metrics' inputs; a sit with
    `lead_in` (the walk's world joints from `state`'s frame on) fades in over them and lasts
    their frames longer (`segments.interact`)."""
    scene = leg.scene
    navigation, lifting = (models["navigation"], encoders["navigation"]), (models["lifting"], encoders["lifting"])
    interaction = (models["interaction"], encoders["interaction"])
    if leg.kind == "walk":
        if state is not None:  # routed again from where the person actually stands
            scene = walk_scene(scene, state.pose(), leg.text, cfg.margin, f"--plan {cfg.plan} step {leg.step}")
        segment = walk(cfg, scene, navigation, lifting, leg.text, state, lap)
        return segment, {"scene": scene}
    if leg.kind == "sit":
        frames = cfg.interaction_frames + (0 if lead_in is None else len(lead_in) - 1)
        segment = interact(cfg, scene, interaction, leg.text, state, scene.seated, frames, "sit", lead_in=lead_in)
        lap("interaction")
        return segment, {"scene": scene}
    goal = standing_pose(scene.grid, state.pose(), float(models["navigation"].mean[1]))
    if goal is None:  # no free floor around where the body actually sits: the planned place (checked free)
        goal = standing_pose(scene.grid, scene.seated, float(models["navigation"].mean[1]))
    segment = interact(cfg, scene, interaction, leg.text, state, goal, cfg.stand_up_frames, "stand_up", cfg.feet_weight)
    lap("interaction")
    return segment, {"scene": scene, "goal": goal.position}


def _leg_metrics(segment: Segment, joints: np.ndarray, inputs: dict) -> dict:
    scene = inputs["scene"]
    if segment.kind == "walk":
        return walk_metrics(scene, joints, segment.predicted_world, segment.lifted_joints, segment.root)
    if segment.kind == "sit":
        return sit_metrics(scene, joints)
    return stand_up_metrics(scene, joints, inputs["goal"])


# A seat is reached when the seated pelvis ends within this of its goal (issue 28's acceptance).
SEAT_REACHED_M = 0.15


def _plan_summary(steps: list[dict], joins: list[dict]) -> dict:
    """What the plan's acceptance reads: every join smooth, every seat reached (within
    `SEAT_REACHED_M` and seated on it), the walks' largest collision and body-in-furniture ratios."""
    walks = [s["metrics"]["navigation"] for s in steps if s["kind"] == "walk"]
    sits = [s["metrics"] for s in steps if s["kind"] == "sit"]
    return {"joins_smooth": all(j["smooth"] for j in joins), "smooth_joins": sum(j["smooth"] for j in joins),
            "joins": len(joins), "seats": len(sits),
            # The sampler imposes the goal pelvis on the last frame, so the error alone is ~0 by
            # construction: reached also needs the independent ray cast onto the seat, and the
            # last step says whether the pelvis snapped there.
            "seats_reached": sum(s["seated_pelvis_error_m"] <= SEAT_REACHED_M and bool(s["seated_on_target"])
                                 for s in sits),
            "seated_on_target": sum(bool(s["seated_on_target"]) for s in sits),
            "last_pelvis_step_m_max": max((s["last_pelvis_step_m"] for s in sits), default=0.0),
            "walking_collision_ratio_max": max((w["collision_ratio"] for w in walks), default=0.0),
            "interaction_pelvis_off_floor_ratio_max": max((s["metrics"]["pelvis_off_floor_ratio"] for s in steps
                                                           if s["kind"] != "walk"), default=0.0),
            "walking_body_in_furniture_ratio_max": max((w["body_in_furniture"]["ratio"] for w in walks), default=0.0)}


def generate(cfg: GenerateConfig, load: Callable[[dict[str, Path]], Models] = load_models) -> dict:
    """Run the legs (walk and sit, or the plan's) and write the output folder; returns the
    report. `load` gives the models (a batch passes one that keeps them across rows)."""
    clock = _Clock()
    checkpoints, legs = check_inputs(cfg)
    if cfg.threads is not None:
        torch.set_num_threads(cfg.threads)
    clock.lap("scene")
    models, encoders = load(checkpoints)
    clock.lap("model_loading")
    for name, trained in models.items():
        if cfg.steps > trained.config.diffusion.num_steps:
            raise UsageError(f"--steps {cfg.steps}: the {name} model ({checkpoints[name]}) was trained on "
                             f"{trained.config.diffusion.num_steps} steps, the most it can be sampled with")
    clock.take_leg()
    state, done, overlaps = None, [], []
    longest = models["interaction"].config.denoiser.max_frames
    for leg in legs:
        lead_in, overlap = None, 0
        if leg.kind == "sit" and done and done[-1][1].kind == "walk":
            # The sit starts `overlap` frames before the walk's end and fades in over them.
            walked = done[-1][1]
            overlap = max(0, min(cfg.join_frames, len(walked.joints) - 2, longest - cfg.interaction_frames))
            if overlap > 0:
                begin = len(walked.joints) - 1 - overlap
                lead_in, state = walked.joints[begin:], walked.state_at(begin)
                done[-1] = (*done[-1][:1], walked.until(begin), *done[-1][2:])
        if done:
            overlaps.append(overlap)
        segment, inputs = _run_leg(cfg, leg, models, encoders, state, clock.lap, lead_in)
        done.append((leg, segment, inputs, clock.take_leg()))
        state = segment.end
    # Each segment's first frame is the frame the one before ended in: the joined motion keeps it once.
    joints = np.concatenate([done[0][1].joints] + [segment.joints[1:] for _, segment, _, _ in done[1:]])
    features = np.concatenate([done[0][1].features] + [segment.features[1:] for _, segment, _, _ in done[1:]])
    ranges, begin = [], 0
    for _, segment, _, _ in done:
        ranges.append([begin, begin + len(segment.joints)])
        begin += len(segment.joints) - 1
    steps = [{"kind": leg.kind, "text": leg.text, "plan_step": leg.step, "implied": leg.implied,
              **({"target": leg.scene.chair.instance_id} if leg.kind != "walk" or leg.scene.chair is not None else {}),
              "frame_range": frames, "seconds": seconds, "metrics": _leg_metrics(segment, joints[slice(*frames)], inputs)}
             for (leg, segment, inputs, seconds), frames in zip(done, ranges)]
    joins = [{"from_step": k, "to_step": k + 1, **join_check(joints, ranges[k][0] + 1, done[k][1].joints[0], overlaps[k - 1])}
             for k in range(1, len(done))]
    seats = [leg.scene.chair for leg in legs if leg.kind == "sit"]
    report = {
        "inputs": {**{k: str(v) if isinstance(v, Path) else v for k, v in dataclasses.asdict(cfg).items()},
                   "chair": seats[-1].instance_id if seats else None, "chair_model": seats[-1].model_id if seats else None,
                   "chairs": [chair.instance_id for chair in seats],
                   "start_pose": [*map(float, legs[0].scene.start.position), float(np.degrees(legs[0].scene.start.yaw))],
                   "checkpoints": {k: str(v) for k, v in checkpoints.items()},
                   "stages": {k: m.config.stage for k, m in models.items()}},
        "seed": cfg.seed, "fps": FPS, "num_frames": len(joints),
    }
    if cfg.plan is None:
        (walked, sat) = steps
        report["frame_ranges"] = {"navigation": walked["frame_range"], "lifting": walked["frame_range"],
                                  "interaction": sat["frame_range"]}
        report["metrics"] = {**walked["metrics"], "interaction": sat["metrics"],
                             "joins": {"navigation_to_interaction": {k: v for k, v in joins[0].items()
                                                                     if k not in ("from_step", "to_step")}}}
    else:
        report["metrics"] = {"plan": _plan_summary(steps, joins), "joins": joins}
    report["steps"] = steps
    walks = [inputs["scene"] for leg, _, inputs, _ in done if leg.kind == "walk"]  # as routed, with their seats
    files = write_outputs(cfg, walks, joints.astype(np.float32), features.astype(np.float32))
    clock.lap("writing")
    if cfg.video:
        files.update(write_video(legs[0].scene, joints, cfg.out, FPS))
        clock.lap("video")
    report["files"] = {name: path.name for name, path in {**files, "report": Path(cfg.out) / "report.json"}.items()}
    stages = ("navigation", "lifting", "interaction")
    seconds = clock.seconds
    report["seconds"] = {**seconds, "stages_total": round(sum(seconds.get(k, 0.0) for k in stages), 3),
                         "total_without_model_loading": round(sum(v for k, v in seconds.items() if k != "model_loading"), 3)}
    atomic_write_json(Path(cfg.out) / "report.json", report)
    return report
