"""Command line: ``python -m vehicle_rigs <command>`` (or the ``vehicle-rigs`` console script).

Commands:
    build [--fmu-dir D]                  build the FMUs and pack every rig in ssp/ into ssp/<ID>.ssp
    list                                 list the rigs
    ssp-sources                          rewrite the rig sources in ssp/ from the maneuver catalogue
    run RIG [--out DIR] [--plots]        run one rig (ID, folder or .ssp), print and save its scores
    run-all [--out DIR] [--plots]        run every rig
    score RESULT.csv [--rig NAME]        score a result written by run (CSV) again
    regress THRESHOLDS [RIGS...]         run rigs, compare with a thresholds JSON; exit 1 on a miss
    envelope [IDS...]                    plant-only runs: the maneuvers' achieved envelopes

Results go to ``results/<rig>/``: ``<rig>.csv``, ``<rig>.mat``, ``<rig>_score.json`` and, with
``--plots``, PNG figures of every estimate against the truth.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from vehicle_plant.maneuvers import MANEUVERS, maneuver

from .calibration import flag_reliability, format_calibration, output_calibration, validity_bounds
from .campaign import load_campaign, run_campaign
from .cross_check import write_cross_check
from .envelope import envelope, format_table
from .fmu_runner import DEFAULT_FMU_DIR, run_plant_rig
from .interface_doc import interface_markdown
from .realtime import RealtimePacer
from .scoring import check_thresholds, format_scores, score, write_json
from .ssp_master import RigError, load_rig, pack_rig, read_csv, run_rig, write_csv, write_mat
from .ssp_sources import SSP_DIR, write_all

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "results"


def build(fmu_dir: Path = DEFAULT_FMU_DIR, ssp_dir: Path = SSP_DIR) -> list[Path]:
    """Build the FMUs, then pack every rig folder of ``ssp_dir`` into ``<ID>.ssp`` beside it."""
    sys.path.insert(0, str(ROOT))
    import build_fmu

    built = build_fmu.build(fmu_dir)
    for folder in sorted(p for p in ssp_dir.iterdir() if (p / "SystemStructure.ssd").is_file()):
        built.append(pack_rig(folder, fmu_dir, ssp_dir / f"{folder.name}.ssp"))
    return built


def resolve_rig(name: str, ssp_dir: Path | None = None) -> Path:
    path = Path(name)
    if path.exists():
        return path
    archive = (ssp_dir or SSP_DIR) / f"{name.upper()}.ssp"
    if archive.is_file():
        return archive
    raise RigError(f"rig {name!r}: neither a path nor {archive} (run `python -m vehicle_rigs build`)")


def _progress(label: str):
    def report(fraction: float) -> None:
        filled = int(fraction * 30)
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (30 - filled)}] {fraction * 100:5.1f} %")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return report


def run_one(name: str, out: Path, plots: bool = False, realtime: bool = False):
    """Run rig ``name``, write its results and score; ``realtime`` paces it to the wall clock and
    prints the per-step latency report (``vehicle_rigs.realtime``)."""
    rig = load_rig(resolve_rig(name))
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
    p_build.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    sub.add_parser("list", help="list the rigs")
    sub.add_parser("ssp-sources", help="rewrite ssp/ from the maneuver catalogue")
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
        p.add_argument("--plots", action="store_true", help="also write PNG plots")
    p_score = sub.add_parser("score", help="score a result CSV")
    p_score.add_argument("csv", type=Path)
    p_score.add_argument("--rig", default=None, help="rig name (default: the file name)")
    sub.add_parser("interface", help="print the estimator FMU's interface (Markdown, from the interface table)")
    p_camp = sub.add_parser("campaign", help="run a campaign file on Dask")
    p_camp.add_argument("file", type=Path)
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
    p_env = sub.add_parser("envelope", help="plant-only runs: achieved envelopes")
    p_env.add_argument("ids", nargs="*")
    p_env.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    return parser


def _build(args) -> int:
    for path in build(args.fmu_dir):
        print(f"built {path}")
    return 0


def _list(args) -> int:
    for m in MANEUVERS.values():
        print(f"{m.id:<4} {m.duration_s:5.1f} s  {m.title}  [{m.vehicle}, {m.payload}, mu {m.road_mu}]")
    return 0


def _ssp_sources(args) -> int:
    for path in write_all():
        print(f"wrote {path}")
    return 0


def _run_rigs(args) -> int:
    """``run``, ``run-all`` and ``regress``: run rigs, print and save their scores (and for
    ``regress`` compare them with the thresholds file)."""
    if args.command == "run":
        names = [args.rig]
    elif args.command == "run-all":
        names = list(MANEUVERS)
    else:
        thresholds = json.loads(args.thresholds.read_text())
        names = args.rigs or list(thresholds)
    realtime = getattr(args, "realtime", False)
    scores = [run_one(n, args.out, args.plots, realtime) for n in names]
    print(format_scores(scores))
    write_json(scores, args.out / "scores.json")
    if args.command != "regress":
        return 0
    misses = check_thresholds(scores, thresholds)
    for miss in misses:
        print(f"REGRESSION: {miss}")
    checked = sum(len(v) for k, v in thresholds.items() if k in {s.rig for s in scores})
    print(f"{checked - len(misses)} passed, {len(misses)} failed")
    return 1 if misses else 0


def _score(args) -> int:
    print(format_scores([score(args.rig or args.csv.stem, read_csv(args.csv))]))
    return 0


def _campaign(args) -> int:
    try:
        campaign = load_campaign(args.file, args.set_name)
        own = load_campaign(args.file).set_name if args.set_name else campaign.set_name
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    folder = campaign.name if campaign.set_name == own else f"{campaign.name}-{campaign.set_name}"
    out = args.out or RESULTS / "campaigns" / folder
    print(f"campaign {campaign.name}: {len(campaign.runs)} runs on the {campaign.set_name} set -> {out}")
    rows = run_campaign(campaign, out, args.scheduler, args.fmu_dir, args.workers, args.timeout)
    summary = (out / "summary.txt").read_text()
    print(summary, end="")  # ends with the targets' "N passed, M failed"
    failed_runs = sum(r.get("error") is not None for r in rows)
    missed = not summary.rstrip().endswith(" 0 failed")
    return 1 if failed_runs or missed else 0


def _interface(args) -> int:
    print(interface_markdown(), end="")
    return 0


def _cross_check(args) -> int:
    folder = write_cross_check(resolve_rig(args.rig), args.fmu_dir, args.out)
    for path in sorted(folder.iterdir()):
        print(f"wrote {path}")
    return 0


def _envelope(args) -> int:
    rows = [envelope(maneuver(mid), run_plant_rig(maneuver(mid), args.fmu_dir)) for mid in args.ids or list(MANEUVERS)]
    print(format_table(rows))
    return 0


_COMMANDS = {"build": _build, "list": _list, "ssp-sources": _ssp_sources, "run": _run_rigs, "run-all": _run_rigs,
             "regress": _run_rigs, "score": _score, "campaign": _campaign, "interface": _interface,
             "cross-check": _cross_check, "envelope": _envelope}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except RigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
