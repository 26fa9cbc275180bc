"""Tiny procedural sources for build tests: houses, a HumanML3D folder with bad entries."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from loco3dfront.procedural import ProceduralConfig, generate_dataset
from motion.features import features_to_joints, joints_to_features
from motion.formats.humanml3d import Caption, HumanML3DClip, write_humanml3d
from motion.splits import SPLIT_FILES
from motion.synth.dataset import split_of
from motion.synth.locomotion import synthesize_locomotion


def write_houses(root: Path, houses: int, seed: int = 0) -> tuple[Path, Path]:
    """Procedural 3D-FRONT + 3D-FUTURE folders under `root`."""
    generate_dataset(root, houses, seed, ProceduralConfig())
    return root / "3D-FRONT", root / "3D-FUTURE-model"


def write_locomotion(root: Path, clips: int, seed: int = 0,
                     splits: dict[str, list[str]] | None = None) -> Path:
    """A HumanML3D folder of synthesized locomotion clips (joints recovered from features),
    with `all.txt` and the split files `splits` (default: the procedural source's own,
    `motion.synth.dataset.split_of`; `{}` writes none)."""
    written = []
    for i in range(clips):
        clip = synthesize_locomotion(f"{i:06d}", seed)
        features = joints_to_features(clip.joints)
        written.append(HumanML3DClip(f"{i:06d}", features_to_joints(features), features,
                                     [Caption(t, []) for t in clip.captions], Path("synth")))
    ids = [c.motion_id for c in written]
    if splits is None:
        splits = {name: [i for i in ids if split_of(i) == name] for name in SPLIT_FILES}
    folder = root / "HumanML3D"
    write_humanml3d(folder, written, {**splits, "all": ids})
    return folder


def corrupt_house(front: Path) -> Path:
    """Add a house JSON that does not parse."""
    path = front / "zz-corrupt.json"
    path.write_text('{"uid": "broken", "furniture": [')
    return path


def remove_one_model(future: Path) -> str:
    """Delete the OBJ of the first model in model_info.json that has one; returns its model_id."""
    for entry in json.loads((future / "model_info.json").read_text()):
        obj = future / entry["model_id"] / "raw_model.obj"
        if obj.exists():
            obj.unlink()
            return entry["model_id"]
    raise AssertionError("no model to remove")


def add_nan_clip(folder: Path, motion_id: str = "999999") -> str:
    """A clip whose joints hold NaN."""
    joints = np.full((60, 22, 3), np.nan, dtype=np.float32)
    np.save(folder / "new_joints" / f"{motion_id}.npy", joints)
    np.save(folder / "new_joint_vecs" / f"{motion_id}.npy", np.zeros((60, 263), np.float32))
    (folder / "texts" / f"{motion_id}.txt").write_text("a person walks forward.#a/DET person/NOUN walk/VERB forward/ADV#0.0#0.0\n")
    train = folder / SPLIT_FILES["train"]
    if train.is_file():
        train.write_text(train.read_text() + f"{motion_id}\n")
    return motion_id


def write_sitting_takes(samp: Path, takes: int, seed: int = 0) -> list[Path]:
    """Synthesized sitting takes as BVH (with the synthesizer's sidecars) in a SAMP folder."""
    from motion.synth.dataset import take_id, write_take

    samp.mkdir(parents=True, exist_ok=True)
    for index in range(takes):
        write_take(index, seed, samp)
    return [samp / f"{take_id(i)}.bvh" for i in range(takes)]


def write_walking_take(samp: Path, name: str = "walk-only") -> Path:
    """A BVH take in which nobody sits down (a locomotion clip)."""
    from motion.formats.bvh import write_bvh_from_joints

    path = samp / f"{name}.bvh"
    write_bvh_from_joints(path, synthesize_locomotion("000042", 0).joints, 20.0)
    return path


def add_broken_seats(future: Path) -> dict[str, str]:
    """Two seating models in model_info.json: a box missing its top face (repairable) and a
    mesh that is a single open triangle (rejected). Returns {"repairable": id, "broken": id}."""
    import trimesh

    from sampaug.chairs import MESH_FILE, MODEL_INFO, merge_model_info

    ids = {"repairable": "seat-open-box", "broken": "seat-one-triangle"}
    box = trimesh.creation.box((0.45, 0.45, 0.45))
    box.apply_translation((0.0, 0.225, 0.0))
    top = np.flatnonzero(box.face_normals[:, 1] > 0.9)
    open_box = trimesh.Trimesh(box.vertices, np.delete(box.faces, top, axis=0), process=False)
    triangle = trimesh.Trimesh([[0, 0.4, 0], [0.4, 0.4, 0], [0, 0.4, 0.4]], [[0, 1, 2]], process=False)
    for mesh, model_id in ((open_box, ids["repairable"]), (triangle, ids["broken"])):
        (future / model_id).mkdir(parents=True, exist_ok=True)
        mesh.export(future / model_id / MESH_FILE, file_type="obj")
    merge_model_info(future / MODEL_INFO, [
        {"model_id": model_id, "super-category": "Pier/Stool", "category": "Pier/Stool"} for model_id in ids.values()
    ])
    return ids
