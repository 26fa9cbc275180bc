"""Commands on models: `train` (make train), `train-stage`, `sample`, `evaluate`, `evaluator`
(make evaluator), `bench` (registered by `pipelines.cli.main`)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

from tqdm import tqdm

from contract.dataset import open_dataset
from contract.tables import LOCO3DFRONT, SAMPAUG
from pipelines.checks import (
    UsageError,
    input_checkpoint,
    input_dataset,
    input_file,
    input_model,
    output_dir,
    output_file,
    positive,
)
from pipelines.cli.options import add_options, values_from

PIPELINE_STAGES = ("nav_base", "nav_scene", "body_base", "body_object")


def _print(value: object) -> int:
    print(json.dumps(value, indent=2))
    return 0


def _split(dataset: Path, split: str, name: str = LOCO3DFRONT) -> None:
    splits = open_dataset(dataset, name).manifest.splits()
    if split not in splits:
        raise UsageError(f"--split {split}: {dataset} has the splits {', '.join(splits)}")


def _train(args: argparse.Namespace) -> int:
    from pipelines.train import StageSettings, TrainPipelineConfig, run_train_pipeline  # noqa: PLC0415

    dataset = input_dataset("--data", args.data, LOCO3DFRONT)
    output_dir("--runs", args.runs)
    stages = {name: StageSettings(**{**dataclasses.asdict(getattr(TrainPipelineConfig(), name)),
                                     **values_from(args, StageSettings, f"{name}_", skip_none=True)})
              for name in PIPELINE_STAGES}
    cfg = TrainPipelineConfig(**values_from(args, TrainPipelineConfig), **stages)
    positive("--workers", cfg.workers)
    positive("--threads", cfg.threads)
    for name, settings in stages.items():
        flag = "--" + name.replace("_", "-")
        positive(f"{flag}-steps", settings.steps)
        positive(f"{flag}-batch-size", settings.batch_size)
    _split(dataset, cfg.split)
    if cfg.body:
        _split(input_dataset("--data", args.data, SAMPAUG), cfg.split, SAMPAUG)
    return _print(run_train_pipeline(args.data, args.runs, cfg))


def stage_config(args: argparse.Namespace):
    """The run config of `train-stage`: the config file or the preset, with the overrides."""
    from model.core.config import (  # noqa: PLC0415
        DenoiserConfig,
        ObjectConfig,
        RunConfig,
        TrainConfig,
        preset,
        with_stage,
    )

    if args.config_file is not None:
        if args.preset is not None:
            raise UsageError("--config-file and --preset: give one of them")
        input_file("--config-file", args.config_file, "run config JSON")
        try:
            cfg = RunConfig.read_json(args.config_file)
        except ValueError as error:
            raise UsageError(f"--config-file {error}") from None
    else:
        cfg = preset(args.preset or "paper", args.stage or "nav-base")
    if args.stage is not None and args.config_file is not None:
        cfg = with_stage(cfg, args.stage)
    if args.scene_branch is not None and cfg.stage == "nav-scene":
        cfg.scene.branch = args.scene_branch
    if args.one_stage is not None:
        cfg.scene.one_stage = args.one_stage
    if args.text_encoder is not None:
        cfg.text_encoder = args.text_encoder
    for name, value in values_from(args, DenoiserConfig, skip_none=True).items():
        setattr(cfg.denoiser, name, value)
    for name, value in values_from(args, TrainConfig, skip_none=True).items():
        setattr(cfg.train, name, value)
    for name, value in values_from(args, ObjectConfig, skip_none=True).items():
        setattr(cfg.object, name, value)
    return cfg


def _train_stage(args: argparse.Namespace) -> int:
    from model.stages.registry import BASE_STAGES, needs_base_checkpoint, stage_datasets  # noqa: PLC0415
    from model.stages.train import default_base_checkpoint, train  # noqa: PLC0415

    cfg = stage_config(args)
    for name in stage_datasets(cfg.stage):
        input_dataset("--data", args.data, name)
    output_dir("--out", args.out)
    if args.resume:
        input_checkpoint("--resume", args.out / "last.pt", (cfg.stage,))
    elif (args.out / "last.pt").exists():
        raise UsageError(f"--out {args.out}: holds last.pt; pass --resume or choose another --out")
    elif needs_base_checkpoint(cfg):
        input_checkpoint("--base", args.base or default_base_checkpoint(args.out, cfg.stage), (BASE_STAGES[cfg.stage],))
    positive("--steps", cfg.train.steps)
    positive("--batch-size", cfg.train.batch_size)
    positive("--penetration-weight", cfg.train.penetration_weight, allow_zero=True)
    positive("--penetration-margin", cfg.train.penetration_margin, allow_zero=True)
    positive("--penetration-grid", cfg.train.penetration_grid)
    last = train(cfg, args.data, args.out, resume=args.resume, base=args.base)
    # Under torchrun every rank runs this command; one prints.
    return _print(str(last)) if int(os.environ.get("RANK", "0")) == 0 else 0


def _sample(args: argparse.Namespace) -> int:
    from model.nav.sample import SampleConfig, sample_to_parquet  # noqa: PLC0415
    from model.stages.nav_body import NAV_BODY, nav_bodies_to_parquet  # noqa: PLC0415
    from model.stages.registry import NAV_STAGES  # noqa: PLC0415
    from pipelines.train import split_rows  # noqa: PLC0415

    trained = input_model("--checkpoint", args.checkpoint, (*NAV_STAGES, NAV_BODY))
    dataset = input_dataset("--data", args.data, LOCO3DFRONT)
    output_file("--out", args.out, (".parquet",))
    cfg = SampleConfig(**values_from(args, SampleConfig))
    _split(dataset, cfg.split)
    positive("--limit", cfg.limit)
    positive("--sample-steps", cfg.sample_steps)
    positive("--batch-size", cfg.batch_size)
    positive("--goal-weight", cfg.goal_weight, allow_zero=True)
    positive("--collision-weight", cfg.collision_weight, allow_zero=True)
    positive("--foot-planting", args.foot_planting, allow_zero=True)
    body = trained.config.stage == NAV_BODY
    if body and args.bodies_out is None:
        raise UsageError(f"--bodies-out: a {NAV_BODY} checkpoint generates bodies; name the .parquet they go to")
    if not body and args.bodies_out is not None:
        raise UsageError(f"--bodies-out: a {trained.config.stage} checkpoint generates root trajectories only "
                         "(lift them to bodies with `lift`)")
    if body and (cfg.goal_weight or cfg.collision_weight):
        raise UsageError(f"--goal-weight, --collision-weight: no test-time guidance for {NAV_BODY} checkpoints")
    if body:
        output_file("--bodies-out", args.bodies_out, (".parquet",))
    with tqdm(total=split_rows(dataset, "pairs", cfg.split, cfg.limit), desc="sample", unit="pair", delay=2) as bar:
        if body:
            return _print(str(nav_bodies_to_parquet(
                trained, dataset, cfg.split, args.out, args.bodies_out, cfg.limit, cfg.sample_steps, cfg.seed,
                foot_planting=args.foot_planting, batch_size=cfg.batch_size, guidance_scale=cfg.guidance_scale,
                device=cfg.device, progress=bar.update)))
        return _print(str(sample_to_parquet(trained, dataset, args.out, cfg, progress=bar.update)))


def _lift(args: argparse.Namespace) -> int:
    import pyarrow.parquet as pq  # noqa: PLC0415

    from model.body.lift import lift_to_parquet  # noqa: PLC0415
    from model.body.sampling import BodySampleConfig  # noqa: PLC0415
    from model.body.trajectory_guidance import InpaintingConfig  # noqa: PLC0415

    trained = input_model("--checkpoint", args.checkpoint, ("body-base",))
    input_file("--trajectories", args.trajectories, "navigation samples Parquet of `sample`")
    dataset = input_dataset("--data", args.data, LOCO3DFRONT)
    output_file("--out", args.out, (".parquet",))
    if args.pelvis_out is not None:
        output_file("--pelvis-out", args.pelvis_out, (".parquet",))
    cfg = BodySampleConfig(**values_from(args, BodySampleConfig))
    inpainting = InpaintingConfig(**values_from(args, InpaintingConfig))
    positive("--sample-steps", cfg.sample_steps)
    positive("--batch-size", cfg.batch_size)
    positive("--trajectory-weight", inpainting.trajectory_weight, allow_zero=True)
    try:
        with tqdm(total=pq.read_metadata(args.trajectories).num_rows, desc="lift", unit="motion", delay=2) as bar:
            return _print(str(lift_to_parquet(trained, args.trajectories, dataset, args.out, cfg, progress=bar.update,
                                              inpainting=inpainting, pelvis_out=args.pelvis_out)))
    except ValueError as error:
        raise UsageError(f"--trajectories {error}") from None


def _interact(args: argparse.Namespace) -> int:
    from model.body.interact import BODY_STAGES, interactions_to_parquet  # noqa: PLC0415
    from model.body.sampling import BodySampleConfig  # noqa: PLC0415
    from pipelines.train import split_rows  # noqa: PLC0415

    trained = input_model("--checkpoint", args.checkpoint, BODY_STAGES)
    dataset = input_dataset("--data", args.data, SAMPAUG)
    _split(dataset, args.split, SAMPAUG)
    output_file("--out", args.out, (".parquet",))
    cfg = BodySampleConfig(**values_from(args, BodySampleConfig))
    positive("--limit", args.limit)
    positive("--sample-steps", cfg.sample_steps)
    positive("--goal-weight", args.goal_weight, allow_zero=True)
    positive("--penetration-weight", args.penetration_weight, allow_zero=True)
    with tqdm(total=split_rows(dataset, "interactions", args.split, args.limit), desc="interact", unit="motion",
              delay=2) as bar:
        return _print(str(interactions_to_parquet(trained, dataset, args.split, args.out, cfg, args.limit,
                                                  goal_weight=args.goal_weight,
                                                  penetration_weight=args.penetration_weight, progress=bar.update)))


def _evaluate_body(args: argparse.Namespace) -> int:
    from contract.parquet import read_table_file  # noqa: PLC0415
    from contract.tables import BODY_SAMPLES, INTERACTION_SAMPLES  # noqa: PLC0415
    from model.body import metrics as body_metrics  # noqa: PLC0415

    input_file("--samples", args.samples, "samples Parquet of `lift` or `interact`")
    if args.per_sample is not None:
        output_file("--per-sample", args.per_sample, (".csv",))
    if args.kind == "lift":
        per_sample = body_metrics.lifting_metrics(read_table_file(args.samples, BODY_SAMPLES).to_pylist())
        summary = body_metrics.summarise_lifting(per_sample)
    else:
        dataset = open_dataset(input_dataset("--data", args.data, SAMPAUG), SAMPAUG)
        samples = read_table_file(args.samples, INTERACTION_SAMPLES).to_pylist()
        rows = {r["sample_id"]: r for r in dataset.table("interactions", columns=["sample_id", "goal_root"]).to_pylist()}
        unknown = [s["sample_id"] for s in samples if s["sample_id"] not in rows]
        if unknown:
            raise UsageError(f"--samples {args.samples}: {len(unknown)} samples are no rows of {dataset.root}, "
                             f"e.g. {unknown[0]!r}")
        per_sample = body_metrics.interaction_metrics(samples, rows, str(dataset.source_folder("future")))
        summary = body_metrics.summarise_interactions(per_sample)
    if args.per_sample is not None:
        per_sample.to_csv(args.per_sample, index=False)
    return _print(summary)


def _evaluate(args: argparse.Namespace) -> int:
    from model.nav.metrics import SplitEvaluator, summarise  # noqa: PLC0415

    dataset = input_dataset("--data", args.data, LOCO3DFRONT)
    _split(dataset, args.split)
    if args.samples is not None:
        input_file("--samples", args.samples, "samples Parquet of `sample`")
    if args.per_pair is not None:
        output_file("--per-pair", args.per_pair, (".csv",))
    evaluator = SplitEvaluator(dataset, args.split)
    try:
        scored = evaluator.score(*evaluator.read_samples(args.samples)) if args.samples else \
            evaluator.score(evaluator.ground_truth())
    except ValueError as error:
        raise UsageError(f"--samples {error}") from None
    if args.per_pair:
        scored.to_csv(args.per_pair, index=False)
    return _print(summarise(scored))


def _evaluator(args: argparse.Namespace) -> int:
    from model.evaluator.net import (  # noqa: PLC0415
        CHECKPOINT,
        METRICS,
        EvaluatorConfig,
        EvaluatorNetConfig,
        EvaluatorTrainConfig,
    )
    from model.evaluator.train import train_evaluator  # noqa: PLC0415

    input_dataset("--data", args.data, LOCO3DFRONT)
    input_dataset("--data", args.data, SAMPAUG)
    out = output_dir("--runs", args.runs) / "evaluator"
    cfg = EvaluatorConfig(EvaluatorNetConfig(**values_from(args, EvaluatorNetConfig)),
                          EvaluatorTrainConfig(**values_from(args, EvaluatorTrainConfig)), args.text_encoder)
    positive("--steps", cfg.train.steps)
    if (out / CHECKPOINT).exists():
        done = json.loads((out / "config.json").read_text()) if (out / METRICS).is_file() else None
        if done is None or {**done, "text_dim": None} != {**cfg.to_dict(), "text_dim": None}:
            raise UsageError(f"--runs {out / CHECKPOINT} exists with other settings or unfinished: move it away")
        return _print(json.loads((out / METRICS).read_text()))
    return _print(train_evaluator(cfg, args.data, out))


def _bench(args: argparse.Namespace) -> int:
    from pipelines.bench import run_benchmarks  # noqa: PLC0415

    output_dir("--out", args.out)
    return _print(run_benchmarks(args.out, args.only))


def _bench_generate(args: argparse.Namespace) -> int:
    from contract.atomic import atomic_write_json  # noqa: PLC0415
    from pipelines.bench.generate import bench_generate  # noqa: PLC0415
    from pipelines.bench.run import machine_info  # noqa: PLC0415

    output_dir("--out", args.out)
    positive("--motions", args.motions)
    for steps in args.steps:
        positive("--steps", steps)
    built = open_dataset(input_dataset("--data", args.data, LOCO3DFRONT), LOCO3DFRONT)
    front, future = built.source_folder("front", args.data), built.source_folder("future", args.data)
    positive("--per-room", args.per_room)
    if args.threads is not None:
        positive("--threads", args.threads)
    result = bench_generate(args.runs, front, future, args.motions, tuple(args.steps), args.seed, tuple(args.rooms),
                            args.heldout or args.out / "heldout-rooms", args.per_room, args.sheets,
                            tuple(args.samplers), args.threads)
    result["machine"] = machine_info()
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "generate.json", result)
    return _print(result)


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register the model commands on `python -m pipelines`."""
    from model.body.sampling import BodySampleConfig  # noqa: PLC0415
    from model.body.trajectory_guidance import InpaintingConfig  # noqa: PLC0415
    from model.core.config import (
        LIFT_FOOT_PLANTING,
        PRESETS,
        SCENE_BRANCHES,
        STAGES,
        DenoiserConfig,
        ObjectConfig,
        TrainConfig,
    )
    from model.core.diffusion import SAMPLERS  # noqa: PLC0415
    from model.nav.sample import SampleConfig  # noqa: PLC0415
    from pipelines.bench import BENCHMARKS  # noqa: PLC0415
    from pipelines.bench.generate import ROOM_SETS  # noqa: PLC0415
    from pipelines.train import StageSettings, TrainPipelineConfig  # noqa: PLC0415

    data_help = "data root holding loco3dfront/ (default: %(default)s)"
    train = commands.add_parser("train", help="the four stages (nav-base, nav-scene, body-base, body-object), the test "
                                              "split sampled, lifted and scored, RUNS/metrics.json (make train)")
    train.add_argument("--data", type=Path, default=Path("data"), help=data_help)
    train.add_argument("--runs", type=Path, default=Path("runs"), help="run folder (default: %(default)s)")
    add_options(train, TrainPipelineConfig)
    train.set_defaults(run=_train)
    for name in PIPELINE_STAGES:
        add_options(train, StageSettings, prefix=f"{name}_", overrides=True,
                    defaults=getattr(TrainPipelineConfig(), name), about=f"the {name.replace('_', '-')} stage")
    for action in train._actions:
        if action.dest == "preset":
            action.choices = sorted(PRESETS)

    stage = commands.add_parser("train-stage", help="train one stage into a run folder (what torchrun runs)")
    stage.add_argument("--data", type=Path, default=Path("data"),
                       help="data root holding the stage's datasets (default: %(default)s)")
    stage.add_argument("--out", type=Path, required=True, help="run folder (e.g. runs/nav-base)")
    stage.add_argument("--stage", choices=STAGES, default=None,
                       help="the stage to train (default: the config file's, else nav-base)")
    stage.add_argument("--preset", choices=sorted(PRESETS), default=None, help="model preset (default: 'paper')")
    stage.add_argument("--config-file", type=Path, default=None, help="a resolved run config JSON instead of a preset")
    stage.add_argument("--scene-branch", choices=SCENE_BRANCHES, default=None,
                       help="nav-scene's branch (default: controlnet; single is the TRACE-style map model)")
    stage.add_argument("--one-stage", action=argparse.BooleanOptionalAction, default=None,
                       help="train branch and base together from scratch")
    stage.add_argument("--text-encoder", default=None, help="minilm[:dir] | clip:dir | hash[:dim]")
    add_options(stage, DenoiserConfig, fields=["known_relative"], overrides=True)
    add_options(stage, TrainConfig, overrides=True)
    add_options(stage, ObjectConfig, overrides=True)
    stage.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    stage.add_argument("--base", type=Path, default=None, help="nav-base checkpoint (default: OUT/../nav-base/last.pt)")
    stage.set_defaults(run=_train_stage)

    sample = commands.add_parser("sample", help="generate root trajectories for the pairs of a split (nav-body: and "
                                                "their whole bodies)")
    sample.add_argument("--checkpoint", type=Path, required=True,
                        help="a nav-base, nav-scene or nav-body checkpoint (last.pt)")
    sample.add_argument("--data", type=Path, default=Path("data"), help=data_help)
    sample.add_argument("--out", type=Path, required=True,
                        help="output .parquet (contract table model.nav_samples; nav-body: the bodies' own pelvis paths)")
    sample.add_argument("--bodies-out", type=Path, default=None,
                        help="nav-body checkpoints (required there): output .parquet of the bodies "
                             "(contract table model.body_samples)")
    sample.add_argument("--foot-planting", type=float, default=LIFT_FOOT_PLANTING,
                        help="nav-body checkpoints: stiffness of the foot planting at every step, as `lift` plants "
                             "its bodies (0: off) (default: %(default)s)")
    add_options(sample, SampleConfig, skip=("device",))
    sample.set_defaults(run=_sample)

    lift = commands.add_parser("lift", help="whole bodies along navigation samples (the body-base in-paints them)")
    lift.add_argument("--checkpoint", type=Path, required=True, help="a body-base checkpoint")
    lift.add_argument("--trajectories", type=Path, required=True, help="navigation samples .parquet of `sample`")
    lift.add_argument("--data", type=Path, default=Path("data"), help=data_help)
    lift.add_argument("--out", type=Path, required=True, help="output .parquet (contract table model.body_samples)")
    lift.add_argument("--pelvis-out", type=Path, default=None,
                      help="also write the bodies' own pelvis paths to this .parquet (model.nav_samples, for "
                           "`evaluate`; with --inpainting guide they leave the given trajectories)")
    add_options(lift, BodySampleConfig, skip=("device",), defaults=BodySampleConfig(foot_planting=LIFT_FOOT_PLANTING))
    add_options(lift, InpaintingConfig)
    lift.set_defaults(run=_lift)

    interact = commands.add_parser("interact", help="whole-body interactions for the SAMP augmentation rows of a split")
    interact.add_argument("--checkpoint", type=Path, required=True, help="a body-base or body-object checkpoint")
    interact.add_argument("--data", type=Path, default=Path("data"), help="data root holding sampaug/ (default: %(default)s)")
    interact.add_argument("--split", default="test", help="the SAMP augmentation split to generate (default: %(default)s)")
    interact.add_argument("--limit", type=int, default=None, help="the first N rows only")
    interact.add_argument("--out", type=Path, required=True, help="output .parquet (contract table model.interaction_samples)")
    add_options(interact, BodySampleConfig, skip=("device",))
    interact.add_argument("--goal-weight", type=float, default=0.0, help="test-time goal guidance J_g (paper: 1000)")
    interact.add_argument("--penetration-weight", type=float, default=0.0,
                          help="test-time chair penetration guidance J_p, a step on the predicted x0 "
                               "(1 in `generate` and `make eval`; the paper's 10 is through the denoiser)")
    interact.set_defaults(run=_interact)

    body = commands.add_parser("evaluate-body", help="metrics of lifted bodies or interactions (goal, penetration, skating)")
    body.add_argument("kind", choices=["lift", "interaction"],
                      help="lift: bodies of `lift` (pelvis on the trajectory, skating); interaction: of `interact` "
                           "(goal errors, penetration, skating)")
    body.add_argument("--samples", type=Path, required=True, help="samples .parquet of `lift` or `interact`")
    body.add_argument("--data", type=Path, default=Path("data"),
                      help="data root holding sampaug/ (for interactions) (default: %(default)s)")
    body.add_argument("--per-sample", type=Path, default=None, help="also write the per-sample metrics to this CSV")
    body.set_defaults(run=_evaluate_body)

    evaluate = commands.add_parser("evaluate", help="goal errors and collision ratio of samples (or the ground truth)")
    evaluate.add_argument("--data", type=Path, default=Path("data"), help=data_help)
    evaluate.add_argument("--split", default="test", help="the Loco-3D-FRONT split scored (default: %(default)s)")
    evaluate.add_argument("--samples", type=Path, default=None, help="samples .parquet of `sample` (default: the ground truth)")
    evaluate.add_argument("--per-pair", type=Path, default=None, help="also write the per-pair metrics to this CSV")
    evaluate.set_defaults(run=_evaluate)

    from model.evaluator.net import EvaluatorNetConfig, EvaluatorTrainConfig  # noqa: PLC0415

    evaluator = commands.add_parser("evaluator", help="train the text-motion evaluator into RUNS/evaluator (make evaluator)")
    evaluator.add_argument("--data", type=Path, default=Path("data"),
                           help="data root holding loco3dfront/ and sampaug/ (default: %(default)s)")
    evaluator.add_argument("--runs", type=Path, default=Path("runs"), help="run folder (default: %(default)s)")
    evaluator.add_argument("--text-encoder", default="minilm", help="minilm[:dir] | clip:dir | hash[:dim] (default: %(default)s)")
    add_options(evaluator, EvaluatorNetConfig)
    add_options(evaluator, EvaluatorTrainConfig)
    evaluator.set_defaults(run=_evaluator)

    bench = commands.add_parser("bench", help="benchmarks, one JSON per stage under --out (make bench)")
    bench.add_argument("--out", type=Path, default=Path("bench"), help="folder of the JSON files (default: %(default)s)")
    bench.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS), default=None, help="benchmark names to run")
    bench.set_defaults(run=_bench)

    bench_gen = commands.add_parser("bench-generate", help="generate's seconds and metrics per sampler and step count "
                                    "on trained runs: --out/generate.json")
    bench_gen.add_argument("--runs", type=Path, default=Path("runs"), help="run folder (default: %(default)s)")
    bench_gen.add_argument("--data", type=Path, default=Path("data"),
                           help="data root whose loco3dfront/ names the 3D-FRONT sources (default: %(default)s)")
    bench_gen.add_argument("--out", type=Path, default=Path("bench"),
                           help="folder of generate.json and each run's outputs (default: %(default)s)")
    bench_gen.add_argument("--motions", type=int, default=3, help="rooms, one motion each (default: %(default)s)")
    bench_gen.add_argument("--steps", type=int, nargs="+", default=[1000, 50],
                           help="respaced step counts, each timed on every room (default: %(default)s)")
    bench_gen.add_argument("--samplers", nargs="+", choices=SAMPLERS, default=["ddim"],
                           help="samplers, each run at every --steps count (default: %(default)s)")
    bench_gen.add_argument("--threads", type=int, default=None,
                           help="torch CPU threads of every run (default: torch's, all cores)")
    bench_gen.add_argument("--seed", type=int, default=0, help="seed of every generated motion (default: %(default)s)")
    bench_gen.add_argument("--rooms", nargs="+", choices=ROOM_SETS, default=list(ROOM_SETS),
                           help="room sets: default (the build's sources, --motions rooms) and heldout (rooms no build "
                           "reads, --per-room seats each) (default: %(default)s)")
    bench_gen.add_argument("--heldout", type=Path, default=None,
                           help="folder of the held-out houses, written there when missing (default: --out/heldout-rooms)")
    bench_gen.add_argument("--per-room", type=int, default=3,
                           help="held-out seats per room that generate accepts, one motion each (default: %(default)s)")
    bench_gen.add_argument("--sheets", type=Path, default=None,
                           help="folder for the contact sheets of the last --steps count's runs, "
                           "<set>_<room>_<target>.png (default: none, and no video)")
    bench_gen.set_defaults(run=_bench_generate)
