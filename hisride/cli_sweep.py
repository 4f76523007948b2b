"""The design-sweep commands of the ``hisride`` command line: ``sweep``
(:func:`hisride.sweep.runner.run_sweep` on an embedded Dask cluster or the
one at ``--scheduler``) and ``optimize`` (:func:`hisride.sweep.optimize.run_optimize`)."""

from __future__ import annotations

import argparse

__all__ = ["add_sweep_commands"]


def _workers(text: str) -> int:
    """argparse type of ``--workers``: an integer 1..MAX_WORKERS."""
    from .sweep.runner import MAX_WORKERS
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or not 1 <= n <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"--workers = {text!r}: must be an integer "
                                         f"1 <= N <= {MAX_WORKERS} (default: the cores)")
    return n


def _need(command: str, *modules) -> None:
    """A one-line error naming the sweep extra when one of ``modules`` is missing."""
    import importlib.util
    from .errors import ParameterError
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise ParameterError(command, missing[0], "needs the sweep extra: pip install "
                             "'hisride[sweep]' (dask[distributed], pyarrow, pymoo, tqdm)")


def _cmd_sweep(args) -> int:
    from .cli import _dump
    _need("sweep", "dask", "distributed", "pyarrow", "tqdm")
    from .sweep.runner import run_sweep
    from .sweep.spec import load_spec
    spec = load_spec(args.spec)
    summary = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, progress=not args.quiet)
    if args.json:
        _dump(summary.as_dict())
        return 0
    failed = f", {summary.failed} failed" if summary.failed else ""
    if summary.computed:
        how = (f"{summary.computed} computed in {summary.seconds:.1f} s, "
               f"{summary.designs_per_s:.0f} designs/s on {summary.workers} worker"
               f"{'s' if summary.workers != 1 else ''}")
    else:
        how = "nothing left to compute"
    print(f"sweep: {summary.designs} designs{failed} ({how})")
    print(f"results: {summary.out}/results.parquet")
    return 0


def _cmd_optimize(args) -> int:
    from .cli import _dump
    _need("optimize", "dask", "distributed", "pyarrow", "pymoo")
    from .sweep.optimize import load_optimize, run_optimize
    summary = run_optimize(load_optimize(args.spec), args.out, workers=args.workers,
                           scheduler=args.scheduler, progress=not args.quiet)
    if args.json:
        _dump(summary)
        return 0
    print(f"optimize: {summary['pareto_designs']} Pareto designs from "
          f"{summary['evaluations']} evaluations in {summary['seconds']:.1f} s")
    print(f"results: {summary['out']}/pareto.parquet")
    return 0


def add_sweep_commands(sub, common=None) -> None:
    """Register ``sweep`` on the subparsers ``sub`` (``common`` is accepted for
    symmetry with :func:`hisride.cli_handling.add_handling_commands`; a sweep
    names its vehicle in its spec)."""
    sp = sub.add_parser("sweep", help="evaluate the ride table of many designs (a sweep "
                                      "spec) on Dask, resumable, into a Parquet table")
    sp.add_argument("spec", metavar="SPEC.toml", help="the sweep spec (vehicle, speeds, "
                                                      "outputs, [sample], [[parameters]])")
    sp.add_argument("--out", required=True, metavar="DIR",
                    help="the sweep directory: new, empty, or a previous sweep (a finished "
                         "one is replaced; an unfinished one needs --resume)")
    group = sp.add_mutually_exclusive_group()
    group.add_argument("--workers", type=_workers, default=None, metavar="N",
                       help="worker processes of the embedded Dask cluster (default: the "
                            "cores)")
    group.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the Dask cluster at ADDRESS (e.g. tcp://host:8786) "
                            "instead")
    sp.add_argument("--resume", action="store_true",
                    help="continue the sweep in DIR: compute only the chunks it lacks (the "
                         "spec must be the same)")
    sp.add_argument("--json", action="store_true", help="print designs, failed, seconds, "
                                                        "designs_per_s, out as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    sp.set_defaults(func=_cmd_sweep)

    sp = sub.add_parser("optimize", help="NSGA-II over a sweep spec's parameters with "
                                         "[[objectives]] and [[constraints]], on Dask")
    sp.add_argument("spec", metavar="SPEC.toml", help="a sweep spec plus [[objectives]] "
                                                      "(minimize/maximize = column), "
                                                      "[[constraints]] and [optimize]")
    sp.add_argument("--out", required=True, metavar="DIR",
                    help="new, empty, or a previous optimisation directory")
    group = sp.add_mutually_exclusive_group()
    group.add_argument("--workers", type=_workers, default=None, metavar="N",
                       help="worker processes of the embedded Dask cluster")
    group.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the Dask cluster at ADDRESS instead")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sp.set_defaults(func=_cmd_optimize)
