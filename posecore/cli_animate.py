"""The ``posecore animate`` and ``posecore batch`` subcommands (hooked into :mod:`posecore.cli`).

    posecore animate INPUT -s SPEC -o OUT [--fps N] [--size S] [--fill union|frame] [--once]
                     [--quality Q] [--force]
    posecore batch SOURCE [-s SPEC] [-o OUTDIR] [--ext EXT] [--animate ...] [--workers N]
                   [--scheduler tcp://host:port] [--force]
"""
from __future__ import annotations



def add_commands(sub) -> None:
    """Add the subcommands to ``posecore``'s subparsers."""
    anim = sub.add_parser("animate", help="animate an image by the keys of a spec")
    anim.add_argument("input")
    anim.add_argument("-s", "--spec", required=True, help="pose spec whose parts have keys")
    anim.add_argument("-o", "--output", required=True,
                      help="out.webp, out.png (APNG), out.gif, frame_%%04d.png (one file per frame) or out.ora")
    _animate_options(anim)
    anim.add_argument("--force", action="store_true", help="allow the output to be the input file")
    anim.set_defaults(run=cmd_animate)
    batch = sub.add_parser("batch", help="pose or animate many files on a Dask cluster")
    batch.add_argument("source", help="a folder of images, a glob ('in/*.png') or a manifest (.json)")
    batch.add_argument("-s", "--spec", help="spec for every image (default: NAME.pose.json beside each)")
    batch.add_argument("-o", "--output", help="folder for the outputs (folders and globs)")
    batch.add_argument("--ext", help="output extension (default: the input's; webp with --animate)")
    batch.add_argument("--animate", action="store_true", help="animate every image by its spec's keys")
    _animate_options(batch)
    batch.add_argument("--workers", type=int, default=2,
                       help="worker processes of the local Dask cluster (default 2; 0: no cluster, in this process)")
    batch.add_argument("--scheduler", help="a running Dask scheduler to use instead (tcp://host:8786)")
    batch.add_argument("--force", action="store_true",
                       help="redo finished jobs (and allow an output to be its input)")
    batch.set_defaults(run=cmd_batch)


def _animate_options(p) -> None:
    p.add_argument("--fps", type=float, default=24.0, help="frames per second (default 24)")
    p.add_argument("--size", help="output size: WxH, W, xH or N%% (default: the input's)")
    p.add_argument("--fill", choices=("union", "frame"), default="union",
                   help="fill the vacated area of all frames once (union, default: no flicker) or per frame")
    p.add_argument("--once", action="store_true",
                   help="play once, ending on the last key (default: loop over [0, last key))")
    p.add_argument("--quality", type=int, help="lossy WebP quality 1-100 (default: lossless)")


def _options(args):
    from .animated_files import AnimateOptions
    return AnimateOptions(fps=args.fps, fill=args.fill, size=args.size, quality=args.quality,
                          loop=not args.once)


def cmd_animate(args) -> int:
    import warnings
    from pathlib import Path

    from .batch import Job, run_job
    from .errors import PosecoreWarning
    from .progress import ProgressBar
    job = Job(Path(args.input), Path(args.spec), Path(args.output), _options(args), args.force)
    bar = ProgressBar()
    try:
        messages = run_job(job, progress=bar)
    finally:
        bar.close()
    for message in messages:
        warnings.warn(message, PosecoreWarning, stacklevel=2)
    return 0


def cmd_batch(args) -> int:
    from .batch import jobs_from, run_batch
    from .progress import ProgressBar
    jobs = jobs_from(args.source, args.spec, args.output, args.ext,
                     _options(args) if args.animate else None, args.force)
    bar = ProgressBar()
    done = [0]

    def on_result(result):
        done[0] += 1
        bar(done[0] / len(jobs), f"{result.status}: {result.job.input.name}")
        from .cli import say  # one line each, whatever the names hold
        if result.status == "failed":
            say("error", f"{result.job.label()}: {result.message}")
        for message in result.warnings:
            say("warning", f"{result.job.label()}: {message}")

    try:
        summary = run_batch(jobs, workers=args.workers, scheduler=args.scheduler, force=args.force,
                            on_result=on_result)
    finally:
        bar.close()
    print(summary.line(), flush=True)
    return 2 if summary.count("failed") else 0
