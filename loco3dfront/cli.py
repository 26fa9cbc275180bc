"""Command line: `python -m loco3dfront {rooms, show-room, build, inspect} ...`."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

from loco3dfront.floormap import FloorMapConfig, rasterize_room
from loco3dfront.front import HouseFormatError, read_house
from loco3dfront.meshes import MeshLoadError
from loco3dfront.procedural import ProceduralConfig, generate_dataset
from loco3dfront.procedural.dataset import FUTURE_DIR
from pipelines.executor import ExecutorConfig

Command = Callable[[argparse.Namespace], int]


def _rooms(args: argparse.Namespace) -> int:
    summary = generate_dataset(args.out, args.houses, args.seed, ProceduralConfig(variants_per_kind=args.variants))
    print(json.dumps(asdict(summary), indent=1))
    return 0


def _show_room(args: argparse.Namespace) -> int:
    from loco3dfront.render import draw_room  # matplotlib only when drawing

    future_dir = args.future_dir or args.json.parent.parent / FUTURE_DIR
    try:
        house = read_house(args.json, future_dir)
    except HouseFormatError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    rooms = {room.room_id: room for room in house.rooms}
    rooms.update({room.instance_id: room for room in house.rooms})
    room = rooms.get(args.room)
    if room is None:
        print(f"error: {args.json}: no room {args.room!r}; rooms: {sorted(r.room_id for r in house.rooms)}", file=sys.stderr)
        return 2
    if args.mirrored:
        room = room.mirrored_room()
    try:
        floor_map = rasterize_room(room, FloorMapConfig(resolution=args.resolution))
        draw_room(room, floor_map, args.out)
    except MeshLoadError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(json.dumps({"room": room.room_id, "png": str(args.out), "skips": dict(house.skips)}))
    return 0


def _build(args: argparse.Namespace) -> int:
    # The executor lives in `pipelines` (which imports this package); the CLI is only a front door.
    from pipelines.loco3dfront_build import build_from_args  # noqa: PLC0415

    return build_from_args(args)


def _inspect(args: argparse.Namespace) -> int:
    from loco3dfront.inspect import inspect_pair  # noqa: PLC0415

    try:
        path = inspect_pair(args.data, args.sample_id, args.out)
    except (FileNotFoundError, KeyError, HouseFormatError, MeshLoadError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(json.dumps({"sample_id": args.sample_id, "png": str(path)}))
    return 0


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `build` (also used by `make datasets`)."""
    parser.add_argument("--humanml3d", type=Path, required=True, help="HumanML3D folder")
    parser.add_argument("--front", type=Path, required=True, help="3D-FRONT house JSON folder")
    parser.add_argument("--future", type=Path, required=True, help="3D-FUTURE-model folder")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory (e.g. data/loco3dfront)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rooms-per-clip", type=int, default=10)
    parser.add_argument("--max-motions", type=int, default=None, help="first N motion files only")
    parser.add_argument("--motions-per-shard", type=int, default=24)
    ExecutorConfig.add_arguments(parser)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with one subparser per command."""
    parser = argparse.ArgumentParser(prog="python -m loco3dfront", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    rooms = commands.add_parser("rooms", help="write procedural houses in the 3D-FRONT format")
    rooms.add_argument("--out", type=Path, required=True, help="output folder (gets 3D-FRONT/, 3D-FUTURE-model/)")
    rooms.add_argument("--houses", type=int, default=8)
    rooms.add_argument("--seed", type=int, default=0)
    rooms.add_argument("--variants", type=int, default=ProceduralConfig.variants_per_kind, help="models per furniture kind")
    rooms.set_defaults(run=_rooms)

    show = commands.add_parser("show-room", help="draw a room's floor map to a PNG")
    show.add_argument("json", type=Path, help="house JSON")
    show.add_argument("--room", required=True, help="room id (<stem>_<instanceid>) or instanceid")
    show.add_argument("--out", type=Path, required=True, help="PNG path")
    show.add_argument("--future-dir", type=Path, default=None, help="3D-FUTURE-model folder (default: beside 3D-FRONT/)")
    show.add_argument("--resolution", type=float, default=FloorMapConfig.resolution)
    show.add_argument("--mirrored", action="store_true", help="draw the mirrored room (x negated)")
    show.set_defaults(run=_show_room)

    build = commands.add_parser("build", help="build the Loco-3D-FRONT shards")
    add_build_arguments(build)
    build.set_defaults(run=_build)

    inspect = commands.add_parser("inspect", help="draw a built pair top-down to a PNG")
    inspect.add_argument("data", type=Path, help="data root or the loco3dfront dataset directory")
    inspect.add_argument("sample_id")
    inspect.add_argument("--out", type=Path, required=True, help="PNG path")
    inspect.set_defaults(run=_inspect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status."""
    args = build_parser().parse_args(argv)
    run: Command = args.run
    return run(args)
