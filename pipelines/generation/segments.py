"""The stages of `generate` as steps of one person from the last frame of the motion so far: a
walk (navigation, then lifting along it) and an interaction with a seat (sitting down on it or
standing up from it). Every segment starts from the state the one before ended in (its first
frame is that state's frame, which the joined motion keeps once) and ends in a new state; a sit
after a walk starts from the walk's state some frames before its end (`Segment.state_at`, the
walk cut there by `Segment.until`) and fades in over the walk's frames after it (`interact`'s
`lead_in`).
"""

from __future__ import annotations

from collections.abc import Callable
import dataclasses
from dataclasses import dataclass

import numpy as np
import torch

from model.body.crossfade import crossfade
from model.body.guidance import furniture_penetration_objective
from model.body.interact import PENETRATION_MARGIN, interaction_guidance, interaction_request
from model.body.lift import lift
from model.body.metrics import watertight_chair
from model.body.sampling import BodySampleConfig, GuidanceTerms, generate_bodies, output_body
from model.core.checkpoint import TrainedModel
from model.core.guidance import GuidanceTerm
from model.nav.floormap import RoomMap, crop_floor_map
from model.nav.goals import Pose
from model.nav.paths import frames_for, resample_path
from model.nav.trajectory import NavGuidance, NavRequest, ease_in, sample_navigation
from motion.geometry import rigid_transform, transform_points, wrap_to_pi
from motion.root import INTERACTION_DIM, ROOT_DIM, root_to_heading, split_interaction_vector
from pipelines.generation.collisions import furniture_near
from pipelines.generation.scene import Scene
from sampaug.samples import canonical_bps
from sampaug.sdf import MeshSDFBatch


# Frames over which a walk that continues a motion (after standing up) speeds up from rest.
EASE_IN_FRAMES = 10


@dataclass(frozen=True)
class BodyState:
    """The last frame of a segment: the segment's canonical frame (`to_world`, whose yaw is
    `frame_yaw`), the body's navigation root `[x, y, z, cos θ, sin θ]` and 263-d features in it,
    and its world joints (22, 3)."""

    to_world: np.ndarray
    frame_yaw: float
    root: np.ndarray
    features: np.ndarray
    joints: np.ndarray

    @property
    def heading(self) -> float:
        """The body's heading in its segment's canonical frame."""
        return float(root_to_heading(self.root))

    def anchored(self) -> np.ndarray:
        """The canonical frame of a segment from here: on the floor under the pelvis, facing the
        body's heading."""
        return self.to_world @ rigid_transform(self.heading, [self.root[0], 0.0, self.root[2]])

    def pose(self) -> Pose:
        """The world pelvis position and heading yaw."""
        return Pose(transform_points(self.to_world, self.root[:3]), self.frame_yaw + self.heading)


@dataclass
class Segment:
    """One segment in the world frame: its joints (F, 22, 3) and features (F, 263), the first
    frame the state it started from, and what the metrics of its kind read."""

    kind: str  # walk, sit or stand_up
    joints: np.ndarray
    features: np.ndarray
    end: BodyState
    predicted_world: np.ndarray | None = None  # walk: the navigation model's own pelvis path (F, 3)
    root: np.ndarray | None = None  # walk: the trajectory lifted (F, 5), canonical
    lifted_joints: np.ndarray | None = None  # walk: the lifted joints (F, 22, 3), canonical
    body_root: np.ndarray | None = None  # walk: the lifted body's own navigation root (F, 5), canonical

    def state_at(self, frame: int) -> BodyState:
        """A walk's state at `frame` (the state a next segment may start from)."""
        if self.body_root is None:
            raise ValueError(f"a {self.kind} segment keeps no state but its last")
        return BodyState(self.end.to_world, self.end.frame_yaw, self.body_root[frame], self.features[frame],
                         self.joints[frame])

    def until(self, frame: int) -> Segment:
        """A walk's frames up to `frame` (included), ending in its state there; the navigation
        model's own path stays whole (its arrival is the navigation's)."""
        cut = slice(0, frame + 1)
        return dataclasses.replace(self, joints=self.joints[cut], features=self.features[cut], end=self.state_at(frame),
                                   root=self.root[cut], lifted_joints=self.lifted_joints[cut],
                                   body_root=self.body_root[cut])


def _root(position_c: np.ndarray, yaw: float) -> np.ndarray:
    return np.array([position_c[0], position_c[1], position_c[2], np.cos(yaw), np.sin(yaw)], np.float32)


def _navigate(cfg, scene: Scene, trained: TrainedModel, text, text_prompt: str, height: float,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(canonical_to_world, root, predicted root) of a navigation from `scene.start` to its goal."""
    run = trained.config
    to_world = rigid_transform(scene.start.yaw, scene.start.position)
    to_canonical = np.linalg.inv(to_world)
    goal_height = float(trained.mean[1])
    goal = transform_points(to_canonical, scene.nav_goal.position * [1, 0, 1] + [0, scene.start.position[1], 0])
    frames = frames_for(scene.route, scene.speed, run.denoiser.max_frames)
    route = transform_points(to_canonical, np.insert(resample_path(scene.route, frames), 1, 0.0, axis=1))[:, [0, 2]]
    fm = scene.floor_map
    room_map = RoomMap(torch.from_numpy(fm.walkable.astype(np.uint8)), fm.resolution, *fm.origin)
    request = NavRequest("generate", text_prompt, _root([0.0, height, 0.0], 0.0),
                         _root([goal[0], goal_height, goal[2]], wrap_to_pi(scene.nav_goal.yaw - scene.start.yaw)),
                         frames, crop_floor_map(room_map, to_world, run.floor_crop), route, cfg.blend, cfg.blend_to)
    root, predicted = sample_navigation(trained, request, text, NavGuidance(cfg.nav_goal_weight, cfg.collision_weight,
                                                                            cfg.clearance),
                                        cfg.steps, cfg.guidance_scale, cfg.seed, sampler=cfg.sampler)
    # The sampler imposes the goal on the last frame; where the model stops short that frame is a
    # jump, which the lifted body's root velocity then carries into the interaction's start
    # frame (measured: a 0.41 m step, and a 2.4 m dash in the interaction's first 10 frames).
    # The person ends where the model's own last frame is.
    last = predicted[-1:].copy()
    last[:, 3:] /= np.linalg.norm(last[:, 3:], axis=-1, keepdims=True)  # x0's heading is not unit
    return to_world, np.concatenate([root[:-1], last]), predicted


def _walking_guidance(cfg, scene: Scene, nav_to_world: np.ndarray) -> GuidanceTerms | None:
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


def walk(cfg, scene: Scene, navigation: tuple[TrainedModel, object], lifting: tuple[TrainedModel, object],
         text: str, state: BodyState | None = None, lap: Callable[[str], None] = lambda stage: None) -> Segment:
    """Walk from `scene.start` along `scene.route` to `scene.nav_goal`: the navigation model's
    root trajectory, lifted to a body. From a `state` (e.g. after standing up) the walk starts at
    its pelvis height, speeds up from rest over `EASE_IN_FRAMES` (`ease_in`), and the lifting
    fades its pose in on the first frame over `cfg.known_blend` frames (`lifting_request`); without one, at the walking height the model learnt. `lap`
    is told when the navigation and the lifting are done."""
    trained, encoder = navigation
    height = float(trained.mean[1]) if state is None else float(state.root[1])
    to_world, root, predicted = _navigate(cfg, scene, trained, encoder, text, height)
    if state is not None:
        root = ease_in(root, EASE_IN_FRAMES)
    lap("navigation")
    lifter, lift_encoder = lifting
    sample = BodySampleConfig(cfg.steps, cfg.guidance_scale, seed=cfg.seed, device="cpu", foot_planting=cfg.foot_planting,
                              known_blend=0 if state is None else cfg.known_blend, sampler=cfg.sampler)
    lifted = lift(lifter, ["generate"], [text], [root], sample, lift_encoder,
                  guidance=_walking_guidance(cfg, scene, to_world),
                  starts=None if state is None else [state.features])[0]
    lap("lifting")
    joints = transform_points(to_world, lifted.joints)
    end = BodyState(to_world, scene.start.yaw, lifted.body_root[-1], lifted.features[-1], joints[-1])
    return Segment("walk", joints, lifted.features, end,
                   transform_points(to_world, np.insert(predicted[:, [0, 2]], 1, 0.0, axis=1)), root, lifted.joints,
                   lifted.body_root)


def interact(cfg, scene: Scene, interaction: tuple[TrainedModel, object], text: str, state: BodyState,
             goal: Pose, frames: int, kind: str, feet_weight: float = 0.0, lead_in: np.ndarray | None = None) -> Segment:
    """An interaction with `scene.chair` (sitting down on it, standing up from it) from `state`
    to the world pelvis `goal` on its last frame, in `frames` frames, guided by J_g and J_p (and
    with `feet_weight`, the feet brought down at the end). With `lead_in`, the world joints
    (M, 22, 3) of the motion before from `state`'s frame on, the interaction's first M frames
    fade in over them (`model.body.crossfade`) before the body is put on the skeleton."""
    trained, encoder = interaction
    to_world = state.anchored()
    start_yaw = state.frame_yaw + state.heading
    row = {"sample_id": "generate", "texts": [text], "num_frames": frames,
           "start_interaction": np.concatenate([[0.0, state.root[1], 0.0, 0.0, 1.0], state.features]).astype(np.float32),
           "goal_root": _root(transform_points(np.linalg.inv(to_world), goal.position), wrap_to_pi(goal.yaw - start_yaw))}
    basis_points = None
    if trained.config.stage == "body-object":
        basis = trained.model.basis.cpu().numpy()
        model_mesh = watertight_chair(str(cfg.future), scene.chair.model_id)
        row["bps_object"], row["bps_center"] = canonical_bps(basis, model_mesh, scene.chair.to_world, to_world)
        basis_points = len(basis)
    row["canonical_to_world"] = to_world.ravel()
    guidance = interaction_guidance([row], cfg.interaction_goal_weight, cfg.penetration_weight,
                                    {row["sample_id"]: scene.chair_mesh}, feet_weight)
    request = interaction_request(row, basis_points)
    body = generate_bodies(trained, [request], BodySampleConfig(cfg.steps, cfg.guidance_scale, seed=cfg.seed,
                                                                device="cpu", known_blend=cfg.known_blend,
                                                                sampler=cfg.sampler, skeleton=lead_in is None),
                           encoder, guidance)[0]
    if lead_in is not None:
        lead = transform_points(np.linalg.inv(to_world), lead_in)
        body = output_body(request, body.vectors, crossfade(lead, body.network_joints))
    joints = transform_points(to_world, body.joints)
    root = split_interaction_vector(body.vectors[-1])[0]
    features = body.vectors[:, ROOT_DIM:INTERACTION_DIM]
    return Segment(kind, joints, features, BodyState(to_world, start_yaw, root, features[-1], joints[-1]))
