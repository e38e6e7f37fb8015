"""``python -m posecore_bench [--quick] [--json FILE] [--only SECTION ...]``."""
import argparse
import sys

from . import run_bench

parser = argparse.ArgumentParser(prog="python -m posecore_bench")
parser.add_argument("--quick", action="store_true")
parser.add_argument("--json")
parser.add_argument("--only", nargs="*")
args = parser.parse_args()
sys.exit(run_bench(args.quick, args.json, tuple(args.only) if args.only else None))
