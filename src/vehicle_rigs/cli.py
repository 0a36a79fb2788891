"""Command line: ``python -m vehicle_rigs <command>`` (or the ``vehicle-rigs`` console script).

Commands:
    build [--fmu-dir D] [--rig-dir R]    build the FMUs (./plant_fmus) and pack every catalogue rig
                                         into R/<ID>.ssp (./ssp/packed)
    list                                 list the rigs
    ssp-sources [--out D]                rewrite the catalogue rigs' sources from the maneuver catalogue
    run RIG [--out DIR] [--plots]        run one rig (ID, folder or .ssp), print and save its scores
    run-all [--out DIR] [--plots]        run every rig
    score RESULT.csv [--rig NAME]        score a result written by run (CSV) again
    regress THRESHOLDS [RIGS...]         run rigs, compare with a thresholds JSON; exit 1 on a miss
    envelope [IDS...]                    plant-only runs: the maneuvers' achieved envelopes
    campaign FILE|NAME [--set S]         run a campaign file, or a shipped one by name (standard,
                                         faults, thesis_sensitivity), on a Dask cluster
    results-page [--set S]               docs/results.md and the README's results block from the
                                         standard and fault campaigns' results on set S (and the
                                         GNSS campaigns', --gnss '' for none)
    replay LOG --channels MAP --vehicle V [--reference REF] [--out DIR] [--plots] [--start S]
           [--end S] [--check] [--csv]   run the estimator FMU on a recorded drive (CSV, Parquet,
                                         .mf4), write its estimates, score them against a reference

Every path is relative to the working folder unless given: FMUs in ``plant_fmus/``, packed rigs in
``ssp/packed/``, results in ``results/``; the rig sources and campaign files (the checkout's
``ssp/``) ship with the package.
Results go to ``results/<rig>/``: ``<rig>.csv``, ``<rig>.mat``, ``<rig>_score.json`` and, with
``--plots``, PNG figures of every estimate against the truth.

Every command checks its inputs before it simulates (files exist and parse, output folders are
writable, FMUs are readable, rig, vehicle, signal and metric names are known) and reports a problem
in one line. Exit status: 0 done, 1 a threshold or target missed or a run failed, 2 bad input
(including a gate that would check nothing).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from vehicle_fmus.build import ACCURACY
from vehicle_plant.maneuvers import MANEUVERS, maneuver

from .calibration import flag_reliability, format_calibration, output_calibration, validity_bounds
from .campaign import check_estimator_overrides, load_campaign, resolve_campaign, run_campaign, shipped_campaigns
from .campaign_runs import FMU_FILES
from .campaign_summary import campaign_outcome, checks_nothing
from .cross_check import write_cross_check
from .envelope import envelope, format_table
from .fmu_runner import DEFAULT_FMU_DIR, run_plant_rig
from .input_checks import InputError, check_fmu_folder, check_writable_folder, known, load_thresholds
from .interface_doc import interface_markdown
from .realtime import RealtimePacer
from .scoring import METRIC_NAMES, REQUIRED_COLUMNS, check_thresholds, format_scores, score, write_json
from .ssp_master import Rig, RigError, load_rig, pack_rig, read_csv, run_rig, write_csv, write_mat
from .ssp_sources import RIG_SOURCES, write_all

RESULTS = Path("results")  # relative to the working folder, as every default path
RIG_DIR = Path("ssp") / "packed"  # where `build` packs the rigs and where a rig ID is looked up
# Where builds before 0.3 packed them: a rig ID found only there still runs, with a warning
OLD_RIG_DIR = Path("ssp")


def build(fmu_dir: Path = DEFAULT_FMU_DIR, rig_dir: Path | None = None, sources: Path = RIG_SOURCES) -> list[Path]:
    """Build the FMUs into ``fmu_dir``, then pack every rig folder of ``sources`` (the catalogue's,
    shipped with the package) with them into ``rig_dir/<ID>.ssp``."""
    from vehicle_fmus.build import build as build_fmus

    rig_dir = Path(rig_dir or RIG_DIR)
    built = build_fmus(fmu_dir)
    rig_dir.mkdir(parents=True, exist_ok=True)
    for folder in sorted(p for p in sources.iterdir() if (p / "SystemStructure.ssd").is_file()):
        built.append(pack_rig(folder, fmu_dir, rig_dir / f"{folder.name}.ssp"))
    return built


def packed_rigs(ssp_dir: Path | None = None) -> list[str]:
    """The IDs of the rigs packed in ``ssp_dir`` (default ./ssp/packed)."""
    folder = Path(ssp_dir or RIG_DIR)
    return sorted((p.stem for p in folder.glob("*.ssp")), key=lambda n: (len(n), n)) if folder.is_dir() else []


def resolve_rig(name: str, ssp_dir: Path | None = None) -> Path:
    """A rig by ID (``M3``: ssp/packed/M3.ssp), by rig folder (holding SystemStructure.ssd) or by
    ``.ssp`` path. A folder that is not a rig (``results/M3``) does not shadow the rig of that ID.
    An ID packed only where builds before 0.3 put it (``ssp/M3.ssp``) is used with a warning."""
    path = Path(name)
    if path.suffix == ".ssp" and path.is_file():
        return path
    if path.is_dir() and (path / "SystemStructure.ssd").is_file():
        return path
    archive = Path(ssp_dir or RIG_DIR) / f"{name.upper()}.ssp"
    if archive.is_file():
        return archive
    old = OLD_RIG_DIR / f"{name.upper()}.ssp"
    if ssp_dir is None and name.upper() in MANEUVERS and old.is_file():
        sys.stderr.write(f"warning: rig {name!r}: using {old}, packed by an older build; rigs are now packed into "
                         f"{RIG_DIR}/ (run `python -m vehicle_rigs build`; {old} may then be deleted)\n")
        return old
    if name.upper() in MANEUVERS:
        raise RigError(f"rig {name!r}: {archive} is not built (run `python -m vehicle_rigs build`)")
    if path.exists():
        raise RigError(f"rig {name!r}: {path} is neither a rig folder (with SystemStructure.ssd) nor an .ssp archive")
    raise RigError(f"unknown rig {name!r}; known: {', '.join(packed_rigs(ssp_dir) or MANEUVERS)}, "
                   "or a rig folder or .ssp path")


def _progress(label: str):
    def report(fraction: float) -> None:
        filled = int(fraction * 30)
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (30 - filled)}] {fraction * 100:5.1f} %")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return report


def run_one(rig: Rig | str, out: Path, plots: bool = False, realtime: bool = False):
    """Run ``rig`` (loaded, or by name), write its results and score; ``realtime`` paces it to the
    wall clock and prints the per-step latency report (``vehicle_rigs.realtime``)."""
    if isinstance(rig, str):
        rig = load_rig(resolve_rig(rig))
    pacer = RealtimePacer(rig.step_size) if realtime else None
    start = time.perf_counter()
    result = run_rig(rig, progress=_progress(f"{rig.name:<4}"), pacer=pacer)
    elapsed = time.perf_counter() - start
    sys.stderr.write(f"{rig.name}: {rig.stop_time:.0f} s simulated in {elapsed:.1f} s "
                     f"({rig.stop_time / elapsed:.1f}x real time)\n")
    if pacer is not None:
        print(f"{rig.name}: {pacer.report().format()}")
    folder = out / rig.name
    write_csv(result, folder / f"{rig.name}.csv")
    write_mat(result, folder / f"{rig.name}.mat")
    s = score(rig.name, result)
    write_json([s], folder / f"{rig.name}_score.json")
    calibration = output_calibration(result)
    flags = flag_reliability(result, validity_bounds(rig.component("estimator").parameters))
    (folder / f"{rig.name}_calibration.json").write_text(json.dumps({"outputs": calibration, "flags": flags},
                                                                    indent=1))
    print(format_calibration(rig.name, calibration, flags))
    if plots:
        from .plots import plot_rig

        plot_rig(rig.name, result, folder)
    return s


def run() -> None:
    """The console-script entry point."""
    raise SystemExit(main())


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vehicle_rigs", description="Rigs, scoring and tooling")
    sub = parser.add_subparsers(dest="command", required=True)
    p_build = sub.add_parser("build", help="build the FMUs and pack the rigs")
    p_build.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR, help="default ./plant_fmus")
    p_build.add_argument("--rig-dir", type=Path, default=None,
                         help="the packed rigs' folder (default ./ssp/packed)")
    sub.add_parser("list", help="list the rigs")
    p_sources = sub.add_parser("ssp-sources", help="rewrite the catalogue rigs' sources from the maneuver catalogue")
    p_sources.add_argument("--out", type=Path, default=RIG_SOURCES,
                           help="the folder to write <ID>/ into (default: the package's rig sources: ssp/)")
    p_run = sub.add_parser("run", help="run one rig and score it")
    p_run.add_argument("rig")
    p_run.add_argument("--realtime", action="store_true",
                       help="pace the rig to the wall clock (HIL-style); report step latency and deadline misses")
    p_all = sub.add_parser("run-all", help="run every rig")
    p_reg = sub.add_parser("regress", help="run rigs and compare with thresholds")
    p_reg.add_argument("thresholds", type=Path)
    p_reg.add_argument("rigs", nargs="*")
    for p in (p_run, p_all, p_reg):
        p.add_argument("--out", type=Path, default=RESULTS)
        p.add_argument("--rig-dir", type=Path, default=None,
                       help="where rig IDs are looked up (default ./ssp/packed)")
        p.add_argument("--plots", action="store_true", help="also write PNG plots")
    p_score = sub.add_parser("score", help="score a result CSV")
    p_score.add_argument("csv", type=Path)
    p_score.add_argument("--rig", default=None, help="rig name (default: the file name)")
    sub.add_parser("interface", help="print the estimator FMU's interface (Markdown, from the interface table)")
    p_camp = sub.add_parser("campaign", help="run a campaign file on Dask")
    p_camp.add_argument("file", help="a campaign file, or the name of a shipped one: "
                        f"{', '.join(shipped_campaigns())}")
    p_camp.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: a local cluster)")
    p_camp.add_argument("--workers", type=int, default=None, help="local cluster workers (default: the cores)")
    p_camp.add_argument("--set", dest="set_name", choices=("tuning", "validation", "report"), default=None,
                        help="run the file's grid on this evaluation set (default: the file's own)")
    p_camp.add_argument("--out", type=Path, default=None,
                        help="results folder (default results/campaigns/<name>, <name>-<set> with another --set)")
    p_camp.add_argument("--timeout", type=float, default=900.0, help="wall-time limit of one run [s]")
    p_camp.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    p_cross = sub.add_parser("cross-check", help="write the estimator's FMI cross-check files for a rig")
    p_cross.add_argument("rig", nargs="?", default="M3")
    p_cross.add_argument("--out", type=Path, default=RESULTS / "cross-check")
    p_cross.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    p_cross.add_argument("--rig-dir", type=Path, default=None,
                         help="where rig IDs are looked up (default ./ssp/packed)")
    p_page = sub.add_parser("results-page", help="write docs/results.md from the campaigns' results")
    p_page.add_argument("--set", dest="set_name", choices=("tuning", "validation", "report"), default="report")
    p_page.add_argument("--standard", default="standard", help="the standard campaign (file or shipped name)")
    p_page.add_argument("--faults", default="faults", help="the fault campaign (file or shipped name)")
    p_page.add_argument("--gnss", default="gnss", help="the GNSS campaign (file or shipped name; '' for none)")
    p_page.add_argument("--gnss-faults", default="gnss_faults",
                        help="the GNSS fault campaign (file or shipped name), shown with --gnss")
    p_page.add_argument("--results", type=Path, default=RESULTS, help="the folder holding campaigns/")
    p_page.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    p_page.add_argument("--out", type=Path, default=Path("docs") / "results.md")
    p_page.add_argument("--accuracy", type=Path, default=ACCURACY,
                        help="the accuracy block the estimator FMU's documentation shows (built in by `build`; "
                             "default: the package's FMU sources)")
    p_page.add_argument("--readme", type=Path, default=Path("README.md"),
                        help="the README whose results block is rewritten ('' for none)")
    p_replay = sub.add_parser("replay", help="run the estimator FMU on a recorded log (CSV, Parquet, .mf4)")
    p_replay.add_argument("log", type=Path, help="the log: .csv, .parquet or .mf4")
    p_replay.add_argument("--channels", type=Path, required=True, help="the channel map (TOML, docs/replay.md)")
    p_replay.add_argument("--vehicle", type=Path, required=True,
                          help="the car's data sheet (TOML) in the estimator FMU's parameter names")
    p_replay.add_argument("--reference", type=Path, default=None,
                          help="the reference to score against (default: the log itself, if the map names "
                               "reference columns)")
    p_replay.add_argument("--out", type=Path, default=None, help="results folder (default results/replay/<log>)")
    p_replay.add_argument("--plots", action="store_true", help="PNG plots of the scored estimates with ±2σ bands")
    p_replay.add_argument("--start", type=float, default=None, help="replay from this log time [s]")
    p_replay.add_argument("--end", type=float, default=None, help="replay until this log time [s]")
    p_replay.add_argument("--check", action="store_true", help="check the map against the log; write nothing")
    p_replay.add_argument("--csv", action="store_true", help="write the estimates as CSV instead of Parquet")
    p_replay.add_argument("--gnss", choices=("both", "with", "without"), default="both",
                          help="a log with GNSS: replay without and with it (both, the default), or one")
    p_replay.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    p_env = sub.add_parser("envelope", help="plant-only runs: achieved envelopes")
    p_env.add_argument("ids", nargs="*")
    p_env.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    return parser


def _build(args) -> int:
    check_writable_folder(args.fmu_dir, "FMU folder")
    check_writable_folder(args.rig_dir or RIG_DIR, "rig folder")
    for path in build(args.fmu_dir, args.rig_dir):
        print(f"built {path}")
    return 0


def _list(args) -> int:
    for m in MANEUVERS.values():
        print(f"{m.id:<4} {m.duration_s:5.1f} s  {m.title}  [{m.vehicle}, {m.payload}, mu {m.road_mu}]")
    return 0


def _ssp_sources(args) -> int:
    for path in write_all(check_writable_folder(args.out, "rig sources folder")):
        print(f"wrote {path}")
    return 0


def _run_rigs(args) -> int:
    """``run``, ``run-all`` and ``regress``: run rigs, print and save their scores (and for
    ``regress`` compare them with the thresholds file)."""
    # Everything is checked before the first rig runs: the output folder, every rig, the thresholds.
    check_writable_folder(args.out)
    if args.command == "regress":
        selected = [load_rig(resolve_rig(n, args.rig_dir)) for n in args.rigs]
        names_known = [*dict.fromkeys([*MANEUVERS, *packed_rigs(args.rig_dir), *(r.name for r in selected)])]
        thresholds = load_thresholds(args.thresholds, [r.name for r in selected], names_known, METRIC_NAMES)
        rigs = selected or [load_rig(resolve_rig(n, args.rig_dir)) for n in thresholds]
    else:
        rigs = [load_rig(resolve_rig(n, args.rig_dir))
                for n in ([args.rig] if args.command == "run" else list(MANEUVERS))]
    realtime = getattr(args, "realtime", False)
    scores = [run_one(rig, args.out, args.plots, realtime) for rig in rigs]
    print(format_scores(scores))
    write_json(scores, args.out / "scores.json")
    if args.command != "regress":
        return 0
    checked, misses = check_thresholds(scores, thresholds)
    for miss in misses:
        print(f"REGRESSION: {miss}")
    print(f"{checked - len(misses)} passed, {len(misses)} failed")
    return 1 if misses else 0


def _score(args) -> int:
    result = read_csv(args.csv)
    missing = [c for c in REQUIRED_COLUMNS if c not in result]
    if missing:
        raise InputError(f"{args.csv}: not a rig result: no column {missing[0]!r}"
                         + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    print(format_scores([score(args.rig or args.csv.stem, result)]))
    return 0


def _campaign(args) -> int:
    path = resolve_campaign(args.file)
    try:
        campaign = load_campaign(path, args.set_name)
        own = load_campaign(path).set_name if args.set_name else campaign.set_name
    except ValueError as error:
        raise InputError(str(error)) from None
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: at least 1")
    if not args.timeout > 0:
        raise InputError(f"--timeout {args.timeout}: a positive number of seconds")
    nothing = checks_nothing(campaign)
    if nothing:
        raise InputError(nothing)
    check_fmu_folder(args.fmu_dir, FMU_FILES)
    check_estimator_overrides(campaign, args.fmu_dir)
    folder = campaign.name if campaign.set_name == own else f"{campaign.name}-{campaign.set_name}"
    out = check_writable_folder(args.out or RESULTS / "campaigns" / folder)
    print(f"campaign {campaign.name}: {len(campaign.runs)} runs on the {campaign.set_name} set -> {out}")
    rows = run_campaign(campaign, out, args.scheduler, args.fmu_dir, args.workers, args.timeout)
    print((out / "summary.txt").read_text(), end="")
    outcome = campaign_outcome(rows, campaign)
    print(outcome.format())
    return 0 if outcome.passed else 1


def _interface(args) -> int:
    print(interface_markdown(), end="")
    return 0


def _cross_check(args) -> int:
    check_fmu_folder(args.fmu_dir, ("IntegratedEstimatorFmu.fmu",))
    rig = resolve_rig(args.rig, args.rig_dir)
    load_rig(rig)
    check_writable_folder(args.out)
    folder = write_cross_check(rig, args.fmu_dir, args.out)
    for path in sorted(folder.iterdir()):
        print(f"wrote {path}")
    return 0


def _results_page(args) -> int:
    from .results_page import write_results_page

    check_fmu_folder(args.fmu_dir, FMU_FILES)
    check_writable_folder(args.out.parent, "results page folder")
    readme = args.readme if str(args.readme) else None
    gnss = (resolve_campaign(args.gnss), resolve_campaign(args.gnss_faults)) if args.gnss else None
    page = write_results_page(resolve_campaign(args.standard), resolve_campaign(args.faults), args.set_name,
                              args.results, args.fmu_dir, args.out, readme, Path.cwd(), args.accuracy, gnss)
    print(f"wrote {page}" + (f" and the results block of {readme}" if readme else ""))
    return 0


def _envelope(args) -> int:
    ids = [known("rig", mid, MANEUVERS) for mid in args.ids] or list(MANEUVERS)
    check_fmu_folder(args.fmu_dir, ("ManeuverDriverFmu.fmu", "VehiclePlant.fmu"))
    rows = [envelope(maneuver(mid), run_plant_rig(maneuver(mid), args.fmu_dir)) for mid in ids]
    print(format_table(rows))
    return 0


def _replay(args) -> int:
    from .replay import ESTIMATOR_FMU, replay

    check_fmu_folder(args.fmu_dir, [ESTIMATOR_FMU])
    return replay(args.log, args.channels, args.vehicle, args.fmu_dir / ESTIMATOR_FMU, args.out, args.reference,
                  args.plots, args.start, args.end, args.check, args.csv, args.gnss)


_COMMANDS = {"build": _build, "list": _list, "ssp-sources": _ssp_sources, "run": _run_rigs, "run-all": _run_rigs,
             "regress": _run_rigs, "score": _score, "campaign": _campaign, "interface": _interface,
             "cross-check": _cross_check, "envelope": _envelope, "results-page": _results_page,
             "replay": _replay}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)  # a malformed command line: argparse's message, status 2
    try:
        return _COMMANDS[args.command](args)
    except (InputError, RigError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
