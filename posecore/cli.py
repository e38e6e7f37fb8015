"""The ``posecore`` command line.

    posecore pose INPUT -s SPEC.json -o OUTPUT [--force]
    posecore demo [-o DIR]
    posecore plugins
    posecore bench [--quick] [--json FILE]
    posecore install krita [--resources DIR] [--zip FILE] | gimp [--plug-ins DIR]
    posecore animate INPUT -s SPEC.json -o OUT    posecore batch SOURCE ...  (posecore.cli_animate)

Bad input exits with status 2 and one line ``posecore: error: ...`` on stderr.
"""
from __future__ import annotations

import argparse
import atexit
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

from .errors import PosecoreError, PosecoreWarning, describe


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other bad input
        raise PosecoreError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="posecore", description="Change the pose of a character in a finished 2D illustration.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    pose = sub.add_parser("pose", help="pose the parts of an image as a spec says")
    pose.add_argument("input")
    pose.add_argument("-s", "--spec", required=True, help="pose spec (JSON, format v1)")
    pose.add_argument("-o", "--output", required=True,
                      help="output image; .ora keeps layers, flat formats get the composite")
    pose.add_argument("--force", action="store_true", help="allow the output to be the input file")
    demo = sub.add_parser("demo", help="run on the embedded sample and write pictures")
    demo.add_argument("-o", "--output", default="demo-out", help="folder for the pictures (default demo-out)")
    sub.add_parser("plugins", help="list every strategy by family, with its plugin")
    bench = sub.add_parser("bench", help="benchmarks against the paper's solver and peers")
    bench.add_argument("--quick", action="store_true")
    bench.add_argument("--json", help="write the records to this file")
    bench.add_argument("--only", nargs="+", metavar="SECTION", help="run only these sections")
    inst = sub.add_parser("install", help="install an application adapter")
    inst.add_argument("app", choices=["krita", "gimp"])
    inst.add_argument("--resources", help="Krita resource folder (default: ~/.local/share/krita)")
    inst.add_argument("--plug-ins", dest="plug_ins", help="GIMP plug-ins folder")
    inst.add_argument("--zip", dest="zip_path", metavar="FILE",
                      help="Krita: write the plugin as a zip for Tools > Scripts > Import Python Plugin from File")
    from .cli_animate import add_commands  # posecore animate, posecore batch
    add_commands(sub)
    return p


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwind like Ctrl-C (temp files are removed on the way)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):
    raise Terminated(signum)


def one_line(text) -> str:
    """``text`` with control characters (newlines above all) shown as escapes, so a name
    or path holding one cannot split a message or forge a second ``posecore:`` line."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def say(kind: str, message) -> None:
    print(f"posecore: {kind}: {one_line(message)}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    saved = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        try:
            saved[sig] = signal.signal(sig, _terminate)
        except (ValueError, OSError):  # not the main thread: leave the host's handlers
            pass
    try:
        return _main(argv)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _main(argv) -> int:
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", PosecoreWarning)
            code = run(argv)
            sys.stdout.flush()  # a reader that went away shows here, not at the interpreter's exit
        for w in caught:
            if issubclass(w.category, PosecoreWarning):
                say("warning", w.message)
        return code
    except PosecoreError as exc:  # bad input: its whole message, control characters escaped
        say("error", exc)
        return 2
    except KeyboardInterrupt:
        say("error", "interrupted")
        return 130
    except BrokenPipeError:  # the reader went away (``posecore plugins | head -1``): nothing to say
        try:  # the interpreter's last flush must not fail again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is no file (embedded)
            pass
        return 141  # as a shell reports a command ended by SIGPIPE
    except Terminated as exc:
        say("error", f"terminated by {signal.Signals(exc.signum).name}")
        return 128 + exc.signum
    except Exception as exc:  # out of memory, or a bug: one line (posecore.errors.describe)
        code, message = describe(exc)
        if code == 1 and os.environ.get("POSECORE_DEBUG"):
            raise
        hint = " (set POSECORE_DEBUG=1 for a traceback)" if code == 1 else ""
        say("error", f"{message}{hint}")
        return code


def run(argv) -> int:
    args = _parser().parse_args(argv)
    if hasattr(args, "run"):  # subcommands that carry their own function (animate, batch)
        return args.run(args)
    if args.command == "pose":
        return cmd_pose(args)
    if args.command == "demo":
        from .demo import run_demo
        for path in run_demo(Path(args.output)):
            print(path)
        return 0
    if args.command == "plugins":
        return cmd_plugins()
    if args.command == "bench":
        try:
            from posecore_bench import run_bench
        except ImportError:
            raise PosecoreError("the benchmarks are not installed: they live in a source checkout's "
                                "benchmarks/ folder (./dev bench installs and runs them)") from None
        return run_bench(quick=args.quick, json_path=args.json,
                         only=tuple(args.only) if args.only else None)
    if args.command == "install":
        if args.app == "krita":
            from .install_krita import install
            print(install(args.resources, zip_path=args.zip_path))
        else:
            from .install_gimp import install
            print(install(args.plug_ins))
        return 0
    _parser().print_help()
    return 2


def same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def spec_files(spec) -> list[Path]:
    """The files a spec reads besides the image (its mask images)."""
    return [Path(step.params.path) for part in spec.parts for step in part.selection
            if isinstance(step.params, str) and hasattr(step.params, "path")]


def raw_spec(path: Path):
    """The spec file's JSON for the memory estimate before anything heavy loads (None when it
    cannot be read: :func:`load_spec` says why later)."""
    import json
    import stat
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return None
        with open(path, encoding="utf-8") as f:
            return json.loads(f.read(16 * 1024 * 1024 + 1))
    except (OSError, ValueError, RecursionError):
        return None


def cmd_pose(args) -> int:
    from .headers import preflight
    from .limits import Limits
    src, out = Path(args.input), Path(args.output)
    limits = Limits.from_env().for_spec(raw_spec(Path(args.spec)))
    preflight(src, limits)  # a bomb is refused from its header before numba & co. are loaded
    from . import apply_spec, load_spec, read_document, write_document
    from .formats import format_for
    from .progress import ProgressBar
    if same_file(src, out) and not args.force:
        raise PosecoreError(f"output {out} is the input file; refusing to overwrite it (use --force)")
    fmt = format_for(out, "write")  # unknown output extension fails before any work
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        raise PosecoreError(f"output folder does not exist: {out.parent}")
    if out.is_dir():
        raise PosecoreError(f"output {out} is a folder, not a file")
    if same_file(Path(args.spec), out):
        raise PosecoreError(f"output {out} is the spec file; refusing to overwrite it")
    spec = load_spec(Path(args.spec), limits=limits)
    for used in spec_files(spec):
        if same_file(used, out):
            raise PosecoreError(f"output {out} is the spec's mask {used}; refusing to overwrite it")
    document = read_document(src, limits.for_spec(spec))
    bar = ProgressBar()
    try:
        result = apply_spec(document, spec, progress=bar)
    finally:
        bar.close()
    write_document(out, result.document if getattr(fmt, "layered", False) else result.flat_document())
    return 0


def cmd_plugins() -> int:
    from .plugins import FAMILIES, registry
    reg = registry()
    for family in FAMILIES:
        print(f"{family.replace('_', ' ')}:")
        for name in reg.names(family):
            print(f"  {name:<18} {reg.entry(family, name).plugin}")
    return 0


def entry() -> None:
    """The ``posecore`` command: :func:`main`, then out of the process without tearing down the
    interpreter (freeing numba's and scipy's modules one by one costs ~0.3 s of CPU after a pose).

    The exit functions still run (temporary folders, plugins' handlers) and the streams are
    flushed; with other threads still running, or anything refusing, it exits the usual way."""
    code = main()
    run_exit_functions = getattr(atexit, "_run_exitfuncs", None)
    if run_exit_functions is None or threading.active_count() > 1:
        sys.exit(code)
    try:
        run_exit_functions()
        sys.stdout.flush()
        sys.stderr.flush()
    except Exception:  # a closed pipe, ...: the usual way says so
        sys.exit(code)
    os._exit(code)


if __name__ == "__main__":
    entry()
