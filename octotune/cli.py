"""The ``octotune`` command line.  Each subcommand lives in the module that does its work; the module
provides ``add_arguments(parser)`` and ``run(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import InputError

#: subcommand -> (module, one-line help)
COMMANDS = {
    "synth": ("octotune.synth", "render a synthetic stereo data set"),
    "join": ("octotune.join", "join keyframe poses to their stereo images"),
    "map": ("octotune.mapping", "build an OctoMap .ot from a scan graph (graph2tree's options)"),
    "eval": ("octotune.classify", "classify the voxels of an OctoMap .ot against a data set's ground truth"),
    "params": ("octotune.params", "parameter spaces of the config (eqs 6-13)"),
}


def build_parser(command=None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (the others pull in heavy libraries)."""
    parser = argparse.ArgumentParser(prog="octotune", description="Which parameters of a stereo point cloud "
                                     "and OctoMap pipeline matter, and what to set them to.")
    parser.add_argument("--version", action="version", version=f"octotune {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == command:
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_module=module)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command if command in COMMANDS else None)
    args = parser.parse_args(argv)
    try:
        return int(args._module.run(args) or 0)
    except InputError as exc:
        print(f"octotune {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
