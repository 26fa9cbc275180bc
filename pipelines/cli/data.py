"""Commands on sources and datasets: `datasets`, `build`, `synth`, `rooms`, `show-room`,
`inspect`, `render`, `schema`, `fingerprint`, `compare` (registered by `pipelines.cli.main`)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from contract.atomic import atomic_write_text
from contract.tables import LOCO3DFRONT, SAMPAUG
from pipelines.build.executor import ExecutorConfig
from pipelines.checks import (
    UsageError,
    input_dataset,
    input_dir,
    input_file,
    output_dir,
    output_file,
    positive,
)
from pipelines.cli.options import add_options, values_from

HUMANML3D_SPLIT_FILES = ("train.txt", "val.txt", "test.txt", "all.txt")


def _print(value: object) -> int:
    print(json.dumps(value, indent=1))
    return 0


def _executor(args: argparse.Namespace) -> ExecutorConfig:
    values = values_from(args, ExecutorConfig)
    positive("--workers", values["workers"])
    return ExecutorConfig(**values)


def _datasets(args: argparse.Namespace) -> int:
    from pipelines.build.datasets import SCALES, build_datasets  # noqa: PLC0415

    output_dir("--data", args.data)
    return _print(build_datasets(args.data, SCALES[args.scale], _executor(args), args.scale))


def _bench_datasets(args: argparse.Namespace) -> int:
    from contract.atomic import atomic_write_json  # noqa: PLC0415
    from pipelines.bench.datasets import DatasetsBenchConfig, bench_datasets  # noqa: PLC0415

    from pipelines.build.datasets import SCALES  # noqa: PLC0415

    values = values_from(args, DatasetsBenchConfig)
    if values["scale"] not in SCALES:
        raise UsageError(f"--scale {values['scale']}: not a scale (choose from {', '.join(sorted(SCALES))})")
    positive("--workers", values["workers"])
    positive("--load-every", values["load_every"])
    config = DatasetsBenchConfig(**values)
    output_file("--out", args.out, (".json",))
    if config.data.exists() and (not config.data.is_dir() or any(config.data.iterdir())):
        raise UsageError(f"--data {config.data}: not a new folder (the bench measures a fresh build); "
                         "give an absent or empty one")
    if config.sources is not None:
        input_dir("--sources", config.sources, contains=("HumanML3D", "SAMP", "3D-FRONT"), what="procedural sources")
    result = bench_datasets(config)
    atomic_write_json(args.out, result, sort_keys=False)
    return _print(result)


def check_humanml3d(path: Path) -> None:
    """A HumanML3D folder: `new_joints/`, `texts/` and at least one split file."""
    input_dir("--humanml3d", path, contains=("new_joints", "texts"), what="HumanML3D")
    if not any((Path(path) / name).is_file() for name in HUMANML3D_SPLIT_FILES):
        raise UsageError(f"--humanml3d {path}: not a HumanML3D folder, it has none of the split files "
                         f"{', '.join(HUMANML3D_SPLIT_FILES)}")


def check_future(path: Path) -> None:
    input_dir("--future", path, contains=("model_info.json",), what="3D-FUTURE-model")


def _build_loco3dfront(args: argparse.Namespace) -> int:
    from loco3dfront.build import LocoBuildConfig  # noqa: PLC0415
    from loco3dfront.pairs import PairConfig  # noqa: PLC0415
    from pipelines.build.loco3dfront import timed_build  # noqa: PLC0415

    check_humanml3d(args.humanml3d)
    input_dir("--front", args.front, glob="*.json", what="3D-FRONT house JSON")
    check_future(args.future)
    output_dir("--out", args.out)
    positive("--rooms-per-clip", args.rooms_per_clip)
    pairs = dataclasses.replace(PairConfig(), **values_from(args, PairConfig))
    config = LocoBuildConfig(**values_from(args, LocoBuildConfig), pairs=pairs)
    return _print(timed_build(config, _executor(args), args.allow_empty))


def _build_sampaug(args: argparse.Namespace) -> int:
    from pipelines.build.sampaug import timed_build  # noqa: PLC0415
    from sampaug.build import SampAugBuildConfig  # noqa: PLC0415
    from sampaug.takes import PICKLE_SUFFIX, find_takes  # noqa: PLC0415

    input_dir("--samp", args.samp, what="SAMP takes")
    if not find_takes(Path(args.samp)):
        raise UsageError(f"--samp {args.samp}: no takes (*.bvh or *{PICKLE_SUFFIX}) in it")
    check_future(args.future)
    output_dir("--out", args.out)
    for option, path in (("--smplx-model", args.smplx_model), ("--labels", args.labels)):
        if path is not None:
            input_dir(option, path)
    if args.smplx_model is not None:
        _check_smplx_models(args.smplx_model)
    for option, path, what in (("--annotations", args.annotations, "captions file"),
                               ("--test-takes", args.test_takes, "test takes file")):
        if path is not None:
            input_file(option, path, what)
    config = SampAugBuildConfig(**values_from(args, SampAugBuildConfig))
    return _print(timed_build(config, _executor(args), args.allow_empty))


def _check_smplx_models(folder: Path) -> None:
    """Every SMPL-X model file in `folder` reads safely (`sampaug.smplx_model`), before any work."""
    from motion.errors import MotionInputError  # noqa: PLC0415
    from sampaug.smplx_model import model_files, read_model  # noqa: PLC0415

    for path in model_files(folder):
        try:
            read_model(path)
        except MotionInputError as error:
            raise UsageError(f"--smplx-model {error}") from None


def _synth(args: argparse.Namespace) -> int:
    import time  # noqa: PLC0415

    from motion.synth.dataset import SynthConfig, write_synthetic_dataset  # noqa: PLC0415

    config = SynthConfig(**values_from(args, SynthConfig))
    output_dir("--out", config.out)
    positive("--clips", config.clips, allow_zero=True)
    positive("--takes", config.takes, allow_zero=True)
    positive("--workers", config.workers)
    start = time.perf_counter()
    summary = dataclasses.asdict(write_synthetic_dataset(config))
    return _print({**summary, "out": str(config.out), "seconds": round(time.perf_counter() - start, 2)})


def _rooms(args: argparse.Namespace) -> int:
    from loco3dfront.procedural import ProceduralConfig, generate_dataset  # noqa: PLC0415

    output_dir("--out", args.out)
    positive("--houses", args.houses)
    config = ProceduralConfig(**values_from(args, ProceduralConfig))
    return _print(dataclasses.asdict(generate_dataset(args.out, args.houses, args.seed, config)))


def _heldout_rooms(args: argparse.Namespace) -> int:
    from loco3dfront.heldout import write_heldout  # noqa: PLC0415

    output_dir("--out", args.out)
    return _print(write_heldout(args.out, args.seed))


def _show_room(args: argparse.Namespace) -> int:
    from loco3dfront.floormap import RoomRasterConfig  # noqa: PLC0415
    from loco3dfront.inspect import inspect_room  # noqa: PLC0415
    from loco3dfront.procedural.dataset import FUTURE_DIR  # noqa: PLC0415

    input_file("house JSON", args.json)
    future = args.future or args.json.parent.parent / FUTURE_DIR
    check_future(future)
    output_file("--out", args.out, (".png",))
    raster = RoomRasterConfig(**values_from(args, RoomRasterConfig))
    with drawing_errors():
        return _print(inspect_room(args.json, args.room, args.out, future, raster, args.mirrored))


@contextmanager
def drawing_errors() -> Iterator[None]:
    """A row or room that is not there, or a house or mesh that cannot be read: user errors."""
    from loco3dfront.front import HouseFormatError  # noqa: PLC0415
    from loco3dfront.meshes import MeshLoadError  # noqa: PLC0415

    try:
        yield
    except KeyError as error:
        raise UsageError(error.args[0] if error.args else str(error)) from None
    except (HouseFormatError, MeshLoadError) as error:
        raise UsageError(str(error)) from None


def _inspect(args: argparse.Namespace) -> int:
    output_file("--out", args.out, (".png",))
    with drawing_errors():
        if args.what == "pair":
            from loco3dfront.inspect import inspect_pair  # noqa: PLC0415

            path = inspect_pair(input_dataset("--data", args.data, LOCO3DFRONT), args.sample_id, args.out)
        else:
            from sampaug.inspect import inspect_sample  # noqa: PLC0415

            path = inspect_sample(input_dataset("--data", args.data, SAMPAUG), args.sample_id, args.out)
    return _print({"sample_id": args.sample_id, "png": str(path)})


def _render(args: argparse.Namespace) -> int:
    from motion.formats.joints_file import load_joints  # noqa: PLC0415
    from motion.render import save_animation, save_strip  # noqa: PLC0415

    input_file("motion file", args.input)
    output_file("--out", args.out, (".gif", ".mp4"))
    if args.strip is not None:
        output_file("--strip", args.strip, (".png",))
    positive("--fps", args.fps)
    joints = load_joints(args.input)
    written = [str(save_animation(joints, args.out, fps=args.fps))]
    if args.strip is not None:
        written.append(str(save_strip(joints, args.strip)))
    return _print({"frames": int(len(joints)), "written": written})


def _schema(args: argparse.Namespace) -> int:
    from contract.docs import schema_markdown  # noqa: PLC0415

    text = schema_markdown()
    if args.out is None:
        print(text, end="")
        return 0
    output_file("--out", args.out, (".md",))
    atomic_write_text(args.out, text)
    return _print({"written": str(args.out)})


def _dataset_or_fingerprint(option: str, path: Path) -> Path:
    if path.suffix == ".json":
        return input_file(option, path, "fingerprint JSON")
    return input_dir(option, path, contains=("manifest.json",), what="dataset")


def _fingerprint_of(path: Path) -> dict:
    from contract.fingerprint import fingerprint  # noqa: PLC0415

    if path.suffix != ".json":
        return fingerprint(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UsageError(f"{path}: not a fingerprint JSON ({error})") from None
    if not isinstance(data, dict) or "tables" not in data:
        raise UsageError(f"{path}: not a fingerprint (no 'tables'); make one with `fingerprint DATASET --out F.json`")
    return data


def _fingerprint(args: argparse.Namespace) -> int:
    from contract.fingerprint import fingerprint  # noqa: PLC0415

    input_dir("DATASET", args.dataset, contains=("manifest.json",), what="dataset")
    data = fingerprint(args.dataset)
    if args.out is None:
        return _print(data)
    output_file("--out", args.out, (".json",))
    atomic_write_text(args.out, json.dumps(data, indent=1, sort_keys=True) + "\n")
    return _print({"written": str(args.out), "tables": {name: t["rows"] for name, t in data["tables"].items()}})


def _compare(args: argparse.Namespace) -> int:
    from contract.compare import Tolerances, compare_datasets  # noqa: PLC0415
    from contract.fingerprint import compare_fingerprints  # noqa: PLC0415

    reference = _dataset_or_fingerprint("REFERENCE", args.reference)
    candidate = _dataset_or_fingerprint("CANDIDATE", args.candidate)
    tolerances = Tolerances(**values_from(args, Tolerances))
    if ".json" in (reference.suffix, candidate.suffix):
        problems = compare_fingerprints(_fingerprint_of(reference), _fingerprint_of(candidate), tolerances)
        report = {"reference": str(reference), "candidate": str(candidate), "same": not problems,
                  "tolerances": dataclasses.asdict(tolerances), "problems": len(problems), "first_problems": problems}
    else:
        report = compare_datasets(reference, candidate, tolerances).to_json()
    _print(report)
    return 0 if report["same"] else 1


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register the data commands on `python -m pipelines`."""
    from contract.compare import Tolerances  # noqa: PLC0415
    from loco3dfront.build import LocoBuildConfig  # noqa: PLC0415
    from loco3dfront.floormap import RoomRasterConfig  # noqa: PLC0415
    from loco3dfront.pairs import PairConfig  # noqa: PLC0415
    from loco3dfront.procedural import ProceduralConfig  # noqa: PLC0415
    from motion.synth.dataset import SynthConfig  # noqa: PLC0415
    from pipelines.build.datasets import SCALES  # noqa: PLC0415
    from sampaug.build import SampAugBuildConfig  # noqa: PLC0415

    datasets = commands.add_parser("datasets", help="procedural sources + both dataset builds (make datasets)")
    datasets.add_argument("--data", type=Path, default=Path("data"), help="data root (default: %(default)s)")
    datasets.add_argument("--scale", choices=sorted(SCALES), default="default",
                          help="sizes of the sources and builds: small (tests), default (minutes on a laptop) or "
                               "paper (the paper's 147,704 pairs and 13,346 sitting samples) (default: %(default)s)")
    add_options(datasets, ExecutorConfig)
    datasets.set_defaults(run=_datasets)

    from pipelines.bench.datasets import DatasetsBenchConfig  # noqa: PLC0415

    bench = commands.add_parser("bench-datasets", help="make datasets of one scale built fresh into a new folder: "
                                "every process's peak RSS, stage times, machine and load, as JSON")
    add_options(bench, DatasetsBenchConfig)
    bench.add_argument("--out", type=Path, default=Path("bench") / "datasets_memory.json",
                       help="the JSON file written (default: %(default)s)")
    bench.set_defaults(run=_bench_datasets)

    build = commands.add_parser("build", help="build one dataset from source folders (real or procedural)")
    which = build.add_subparsers(dest="dataset", required=True)
    loco = which.add_parser(LOCO3DFRONT, help="Loco-3D-FRONT: HumanML3D + 3D-FRONT + 3D-FUTURE")
    add_options(loco, LocoBuildConfig)
    add_options(loco, PairConfig, fields=["rooms_per_clip"])
    add_options(loco, ExecutorConfig)
    loco.add_argument("--allow-empty", action="store_true", help="keep a build that wrote no pairs")
    loco.set_defaults(run=_build_loco3dfront)
    aug = which.add_parser(SAMPAUG, help="SAMP augmentation: sitting takes + 3D-FUTURE chairs")
    add_options(aug, SampAugBuildConfig)
    add_options(aug, ExecutorConfig)
    aug.add_argument("--allow-empty", action="store_true", help="keep a build that wrote no interactions")
    aug.set_defaults(run=_build_sampaug)

    synth = commands.add_parser("synth", help="procedural HumanML3D clips and SAMP-style BVH takes")
    add_options(synth, SynthConfig)
    synth.set_defaults(run=_synth)

    rooms = commands.add_parser("rooms", help="procedural houses in the 3D-FRONT / 3D-FUTURE formats")
    rooms.add_argument("--out", type=Path, required=True, help="output folder (gets 3D-FRONT/, 3D-FUTURE-model/)")
    rooms.add_argument("--houses", type=int, default=8, help="house JSON files to write (default: %(default)s)")
    rooms.add_argument("--seed", type=int, default=0,
                       help="global seed; each house derives its generator from it and its index (default: %(default)s)")
    add_options(rooms, ProceduralConfig, fields=["variants_per_kind"])
    rooms.set_defaults(run=_rooms)

    heldout = commands.add_parser("heldout-rooms", help="the held-out houses (no build reads them; bench-generate "
                                  "judges generate in them) in the 3D-FRONT / 3D-FUTURE formats")
    heldout.add_argument("--out", type=Path, required=True,
                         help="output folder (gets 3D-FRONT/, 3D-FUTURE-model/, heldout_summary.json)")
    heldout.add_argument("--seed", type=int, default=0, help="seed of the furniture models' shapes (default: %(default)s)")
    heldout.set_defaults(run=_heldout_rooms)

    show = commands.add_parser("show-room", help="draw a room of a house JSON to a PNG")
    show.add_argument("json", type=Path, help="3D-FRONT house JSON")
    show.add_argument("--room", required=True, help="room id (<stem>_<instanceid>) or instanceid")
    show.add_argument("--out", type=Path, required=True, help="PNG path")
    show.add_argument("--future", type=Path, default=None, help="3D-FUTURE-model folder (default: beside 3D-FRONT/)")
    add_options(show, RoomRasterConfig, fields=["resolution"])
    show.add_argument("--mirrored", action="store_true", help="draw the mirrored room (x negated)")
    show.set_defaults(run=_show_room)

    inspect = commands.add_parser("inspect", help="draw a built pair (top-down) or sample (chair and body)")
    inspect.add_argument("what", choices=["pair", "sample"], help="a Loco-3D-FRONT pair or a SAMP augmentation sample")
    inspect.add_argument("sample_id", help="the row's sample_id (pairs or interactions table)")
    inspect.add_argument("--data", type=Path, default=Path("data"), help="data root (default: %(default)s)")
    inspect.add_argument("--out", type=Path, required=True, help="PNG path")
    inspect.set_defaults(run=_inspect)

    render = commands.add_parser("render", help="stick-figure animation of a .npy or .bvh motion")
    render.add_argument("input", type=Path, help="joints .npy (T, 22, 3), features .npy or .bvh")
    render.add_argument("--out", type=Path, required=True, help="animation: .mp4 (H.264, 640 px) or .gif (320 px)")
    render.add_argument("--strip", type=Path, default=None, help="also write a strip of frames (PNG)")
    render.add_argument("--fps", type=int, default=20, help="frames per second of the animation (default: %(default)s)")
    render.set_defaults(run=_render)

    schema = commands.add_parser("schema", help="the data contract as Markdown (docs/schema.md)")
    schema.add_argument("--out", type=Path, default=None, help="write here instead of printing")
    schema.set_defaults(run=_schema)

    fingerprint = commands.add_parser("fingerprint", help="counts and sums of every column of a build, a few kB, "
                                                          "to compare builds made elsewhere (`compare`)")
    fingerprint.add_argument("dataset", type=Path, metavar="DATASET", help="a dataset folder (holding manifest.json)")
    fingerprint.add_argument("--out", type=Path, default=None, help="write the JSON here instead of printing it")
    fingerprint.set_defaults(run=_fingerprint)

    compare = commands.add_parser(
        "compare", help="whether two builds of the same inputs are the same build within stated tolerances "
                        "(exit 0: same, 1: they differ)",
        description="Two dataset folders are compared row by row (the first problems are listed); a fingerprint "
                    "JSON on either side compares counts and sums. Same seed, lock and machine give the same bytes; "
                    "other CPUs the same within these tolerances.")
    compare.add_argument("reference", type=Path, metavar="REFERENCE",
                         help="the build compared against: a dataset folder or a fingerprint .json")
    compare.add_argument("candidate", type=Path, metavar="CANDIDATE",
                         help="the build to check against REFERENCE: a dataset folder or a fingerprint .json")
    add_options(compare, Tolerances)
    compare.set_defaults(run=_compare)
