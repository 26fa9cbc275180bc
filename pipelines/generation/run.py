"""`python -m pipelines generate`: a room, a seat and two sentences -> one whole-body motion in
the room's world frame that walks to the seat and sits on it.

Stages: navigation (nav-scene root trajectory from the start to a goal in front of the seat,
guided by J_g and J_c and optionally blended towards the route), lifting (body-base in-paints
the body along it), interaction (body-object, or body-base, from the last lifted pose to the
seated pelvis, guided by J_g and J_p); the interaction's first frame is the last lifted frame,
so the joined motion has `N_nav + N_interaction - 1` frames.

Output folder (read by `python -m pipelines view`):

    motion.npy         (N, 22, 3) float32 joints, HumanML3D order, world frame (metres, y up)
    features.npy       (N, 263) float32 HumanML3D features of the stages, joined
    motion.bvh         the joints through the SMPL-skeleton BVH writer (20 fps)
    topdown.png        floor map, furniture, route, trajectory coloured by time, seat, start
    motion.mp4         3-D view of the skeleton among the furniture (H.264 yuv420p, 640 px, 20 fps)
    contact_sheet.png  6 frames of that view, evenly spaced, first and last included (3 x 2)
    report.json        inputs, seed, seconds per stage (model_loading apart), frame ranges,
                       metrics, the folder's files by name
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
from model.body.guidance import furniture_penetration_objective
from model.body.interact import PENETRATION_MARGIN, interaction_guidance, interaction_request
from model.body.lift import lift
from model.body.metrics import watertight_chair
from model.body.sampling import BodySampleConfig, GuidanceTerms, generate_bodies
from model.core.checkpoint import TrainedModel
from model.core.config import LIFT_FOOT_PLANTING
from model.core.guidance import GuidanceTerm
from model.core.text import build_text_encoder
from model.nav.floormap import RoomMap, crop_floor_map
from model.nav.paths import FPS, frames_for, resample_path
from model.nav.trajectory import NavGuidance, NavRequest, sample_navigation
from model.stages.trained import model_from_checkpoint
from motion.geometry import rigid_transform, transform_points, wrap_to_pi
from motion.root import INTERACTION_DIM, ROOT_DIM, root_to_heading
from pipelines.checks import UsageError, input_checkpoint, input_file, positive
from pipelines.generation.collisions import furniture_near
from pipelines.generation.outputs import metrics, write_outputs, write_video
from pipelines.generation.scene import Scene, prepare_scene
from sampaug.samples import canonical_bps
from sampaug.sdf import MeshSDFBatch

NAV_STAGES = ("nav-scene", "nav-base")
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
        nav_text: the walking instruction.
        interact_text: the sitting instruction.
        out: output folder.
        steps: respaced denoising steps of every stage. 20: on 8 procedural rooms (not the
            bench's) as good as 50 on every acceptance figure (joins smooth 8/8 against 7/8, seat
            frames 0.37 against 0.42, walking collision 0 and arrival 0.014 m both) in 3.5 s per
            motion against 8.2 (video apart); 10 steps: 2.1 s, seat frames 0.39.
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
        interaction_frames: frames of the sitting-down stage.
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
    nav_text: str
    interact_text: str
    out: Path
    target: str = "auto"
    start: str = "auto"
    nav_goal: str = "auto"
    sit_pose: str = "auto"
    steps: int = 20
    seed: int = 0
    path: str = "astar"
    blend: float = 0.1
    blend_to: Literal["time", "pace"] = "pace"
    margin: float = 0.4
    interaction_frames: int = 120
    nav_goal_weight: float = 30.0
    collision_weight: float = 1000.0
    clearance: float = 0.0
    furniture_weight: float = 0.0
    interaction_goal_weight: float = 100.0
    penetration_weight: float = 1.0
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


def check_inputs(cfg: GenerateConfig) -> tuple[dict[str, Path], Scene]:
    """The checkpoints and the scene of `cfg`, or a `UsageError` before any model loads."""
    input_file("--front", cfg.front, "3D-FRONT house JSON")
    if not Path(cfg.future).is_dir():
        raise UsageError(f"--future {cfg.future}: no such folder (3D-FUTURE-model)")
    if cfg.steps <= 0 or cfg.interaction_frames < 2:
        raise UsageError("--steps must be > 0 and --interaction-frames >= 2")
    if not 0.0 <= cfg.blend <= 1.0:
        raise UsageError(f"--blend {cfg.blend}: must be in [0, 1]")
    for name in ("nav_goal_weight", "collision_weight", "clearance", "furniture_weight", "interaction_goal_weight",
                 "penetration_weight", "foot_planting", "known_blend"):
        positive(f"--{name.replace('_', '-')}", getattr(cfg, name), allow_zero=True)
    checkpoints = stage_checkpoints(cfg.runs)
    scene = _scene(cfg.front, cfg.future, cfg.room, cfg.target, cfg.start, cfg.nav_text, cfg.interact_text,
                   cfg.path, cfg.margin, cfg.nav_goal, cfg.sit_pose, Path(cfg.front).stat().st_mtime_ns)
    check_checkpoints(checkpoints)  # weights only: nothing in them runs, and no model is built yet
    return checkpoints, scene


@functools.lru_cache(maxsize=16)
def _scene(front: Path, future: Path, room: str, target: str, start: str, nav_text: str, interact_text: str,
           path: str, margin: float, nav_goal: str, sit_pose: str, version: int) -> Scene:
    """`prepare_scene`, once per process for the same request and house file version: a batch
    or a benchmark checks every row first, then generates it."""
    return prepare_scene(front, future, room, target, start, nav_text, interact_text, path, margin, 196, nav_goal,
                         sit_pose)


def _root(position_c: np.ndarray, yaw: float) -> np.ndarray:
    return np.array([position_c[0], position_c[1], position_c[2], np.cos(yaw), np.sin(yaw)], np.float32)


def _navigate(cfg: GenerateConfig, scene: Scene, trained: TrainedModel, text) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(canonical_to_world, root, predicted root) of the navigation stage."""
    run = trained.config
    to_world = rigid_transform(scene.start.yaw, scene.start.position)
    to_canonical = np.linalg.inv(to_world)
    height = float(trained.mean[1])
    goal = transform_points(to_canonical, scene.nav_goal.position * [1, 0, 1] + [0, scene.start.position[1], 0])
    frames = frames_for(scene.route, scene.speed, run.denoiser.max_frames)
    route = transform_points(to_canonical, np.insert(resample_path(scene.route, frames), 1, 0.0, axis=1))[:, [0, 2]]
    fm = scene.floor_map
    room_map = RoomMap(torch.from_numpy(fm.walkable.astype(np.uint8)), fm.resolution, *fm.origin)
    request = NavRequest("generate", cfg.nav_text, _root([0.0, height, 0.0], 0.0),
                         _root([goal[0], height, goal[2]], wrap_to_pi(scene.nav_goal.yaw - scene.start.yaw)), frames,
                         crop_floor_map(room_map, to_world, run.floor_crop), route, cfg.blend, cfg.blend_to)
    root, predicted = sample_navigation(trained, request, text, NavGuidance(cfg.nav_goal_weight, cfg.collision_weight, cfg.clearance),
                                        cfg.steps, cfg.guidance_scale, cfg.seed)
    # The sampler imposes the goal on the last frame; where the model stops short that frame is a
    # jump, which the lifted body's root velocity then carries into the interaction's start
    # frame (measured: a 0.41 m step, and a 2.4 m dash in the interaction's first 10 frames).
    # The person ends where the model's own last frame is.
    last = predicted[-1:].copy()
    last[:, 3:] /= np.linalg.norm(last[:, 3:], axis=-1, keepdims=True)  # x0's heading is not unit
    return to_world, np.concatenate([root[:-1], last]), predicted


def _interact(cfg: GenerateConfig, scene: Scene, trained: TrainedModel, text, nav_to_world: np.ndarray,
              last_root: np.ndarray, last_features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(canonical_to_world, (F, 268) vectors, (F, 22, 3) canonical joints) of the interaction,
    which starts from the last lifted frame."""
    heading = float(root_to_heading(last_root))
    to_world = nav_to_world @ rigid_transform(heading, [last_root[0], 0.0, last_root[2]])
    seated = transform_points(np.linalg.inv(to_world), scene.seated.position)
    start_yaw = scene.start.yaw + heading
    frames = cfg.interaction_frames
    row = {"sample_id": "generate", "texts": [cfg.interact_text], "num_frames": frames,
           "start_interaction": np.concatenate([[0.0, last_root[1], 0.0, 0.0, 1.0], last_features]).astype(np.float32),
           "goal_root": _root(seated, wrap_to_pi(scene.seated.yaw - start_yaw))}
    basis_points = None
    if trained.config.stage == "body-object":
        basis = trained.model.basis.cpu().numpy()
        model_mesh = watertight_chair(str(cfg.future), scene.chair.model_id)
        row["bps_object"], row["bps_center"] = canonical_bps(basis, model_mesh, scene.chair.to_world, to_world)
        basis_points = len(basis)
    row["canonical_to_world"] = to_world.ravel()
    guidance = interaction_guidance([row], cfg.interaction_goal_weight, cfg.penetration_weight,
                                    {row["sample_id"]: scene.chair_mesh})
    body = generate_bodies(trained, [interaction_request(row, basis_points)],
                           BodySampleConfig(cfg.steps, cfg.guidance_scale, seed=cfg.seed, device="cpu",
                                            known_blend=cfg.known_blend), text, guidance)[0]
    return to_world, body.vectors, body.joints


def _walking_guidance(cfg: GenerateConfig, scene: Scene, nav_to_world: np.ndarray) -> GuidanceTerms | None:
    """J_p of the lifted body against the furniture near the route (None when off or none is)."""
    if cfg.furniture_weight <= 0:
        return None
    near, _ = furniture_near(scene, scene.route)
    if not near:
        return None
    sdf = MeshSDFBatch.from_meshes([mesh for _, mesh in near], [name for name, _ in near])
    to_world = torch.from_numpy(nav_to_world.astype(np.float32))[None]

    def terms(chunk: list, num_frames: int) -> list[GuidanceTerm]:
        valid = torch.arange(num_frames)[None] < torch.tensor([len(r.known) for r in chunk])[:, None]
        objective = furniture_penetration_objective(sdf, to_world.expand(len(chunk), -1, -1), valid, PENETRATION_MARGIN)
        return [GuidanceTerm(cfg.furniture_weight, objective, through_network=False)]

    return terms


Models = tuple[dict[str, TrainedModel], dict]


def load_models(checkpoints: dict[str, Path]) -> Models:
    """The trained model and the text encoder of each stage (name -> checkpoint)."""
    models = {name: model_from_checkpoint(path) for name, path in checkpoints.items()}
    return models, {name: build_text_encoder(m.config.text_encoder) for name, m in models.items()}


def generate(cfg: GenerateConfig, load: Callable[[dict[str, Path]], Models] = load_models) -> dict:
    """Run the three stages and write the output folder; returns the report. `load` gives the
    models (a batch passes one that keeps them across rows)."""
    seconds: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[name] = round(now - clock, 3)
        clock = now

    checkpoints, scene = check_inputs(cfg)
    if cfg.threads is not None:
        torch.set_num_threads(cfg.threads)
    lap("scene")
    models, encoders = load(checkpoints)
    lap("model_loading")
    nav_to_world, root, predicted = _navigate(cfg, scene, models["navigation"], encoders["navigation"])
    lap("navigation")
    lifted = lift(models["lifting"], ["generate"], [cfg.nav_text], [root],
                  BodySampleConfig(cfg.steps, cfg.guidance_scale, seed=cfg.seed, device="cpu", foot_planting=cfg.foot_planting),
                  encoders["lifting"], guidance=_walking_guidance(cfg, scene, nav_to_world))[0]
    lap("lifting")
    # The interaction starts from the last lifted body: its pelvis and the heading its features turn by.
    int_to_world, vectors, int_joints = _interact(cfg, scene, models["interaction"], encoders["interaction"],
                                                  nav_to_world, lifted.body_root[-1], lifted.features[-1])
    lap("interaction")
    lifted_world, interaction_world = transform_points(nav_to_world, lifted.joints), transform_points(int_to_world, int_joints)
    joints = np.concatenate([lifted_world, interaction_world[1:]])
    features = np.concatenate([lifted.features, vectors[1:, ROOT_DIM:INTERACTION_DIM]])
    n_nav = len(root)
    ranges = {"navigation": [0, n_nav], "lifting": [0, n_nav], "interaction": [n_nav - 1, len(joints)]}
    report = {
        "inputs": {**{k: str(v) if isinstance(v, Path) else v for k, v in dataclasses.asdict(cfg).items()},
                   "chair": scene.chair.instance_id, "chair_model": scene.chair.model_id,
                   "start_pose": [*map(float, scene.start.position), float(np.degrees(scene.start.yaw))],
                   "checkpoints": {k: str(v) for k, v in checkpoints.items()},
                   "stages": {k: m.config.stage for k, m in models.items()}},
        "seed": cfg.seed, "fps": FPS, "num_frames": len(joints), "frame_ranges": ranges,
        "metrics": metrics(scene, joints, transform_points(nav_to_world, np.insert(predicted[:, [0, 2]], 1, 0.0, axis=1)),
                           lifted.joints, root, n_nav, interaction_world[0]),
    }
    files = write_outputs(cfg, scene, joints.astype(np.float32), features.astype(np.float32))
    lap("writing")
    if cfg.video:
        files.update(write_video(scene, joints, cfg.out, FPS))
        lap("video")
    report["files"] = {name: path.name for name, path in {**files, "report": Path(cfg.out) / "report.json"}.items()}
    stages = ("navigation", "lifting", "interaction")
    report["seconds"] = {**seconds, "stages_total": round(sum(seconds[k] for k in stages), 3),
                         "total_without_model_loading": round(sum(v for k, v in seconds.items() if k != "model_loading"), 3)}
    atomic_write_json(Path(cfg.out) / "report.json", report)
    return report
