"""The `kerf` console script: one subcommand per room, each registered by its own module.

Each module named in COMMANDS has `register(subparsers)`, which adds its parser and
sets `func` (called with the parsed args; returns the exit status or None for 0).
Registration modules import only argparse-level code so `kerf --help` stays fast;
the heavy work is imported inside `func`.
"""
import argparse
import importlib
import logging
import os
import signal
import sys
import threading

from host.errors import KerfError

COMMANDS = [
    "host.dissect.cli",     # kerf dissect lattice|approx
    "host.planar.cli",      # kerf planar
    "gcode.cli",            # kerf gcode
    "hil_sim.cli",          # kerf sim
    "host.link.cli",        # kerf send
    "host.verify.cli",      # kerf verify, kerf calibrate
    "host.run",             # kerf run
]


class OneLineParser(argparse.ArgumentParser):
    """A usage error is one line on stderr, exit 2 (CONTRACTS §1), not argparse's usage block before it; the
    subcommands' parsers are of this class too (add_subparsers makes them so)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser():
    parser = OneLineParser(prog="kerf", description="kerf: design, cut and check dissection puzzles.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


_MAIN_PID = None  # the process that installed _interrupted


def _interrupted(signum, frame):
    if os.getpid() != _MAIN_PID:
        # a forked worker (the dissection searches' pools) inherits this handler, and Pool.terminate() ends its
        # workers with SIGTERM: each had printed a KeyboardInterrupt traceback. It dies as it would have without us.
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    raise KeyboardInterrupt


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = args.debug or "--debug" in argv
    if threading.current_thread() is threading.main_thread():
        # a SIGTERM stops kerf as Ctrl-C does, so that a sender stops the machine before it goes (its default
        # ended the process and left the controller cutting)
        global _MAIN_PID
        _MAIN_PID = os.getpid()
        signal.signal(signal.SIGTERM, _interrupted)
    if not debug:
        # pymodbus logs a refused connection itself, before the one line kerf says about it
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
    try:
        status = args.func(args)
    except KerfError as e:
        if debug:
            raise
        print(f"kerf: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("kerf: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # a fault in kerf itself: one line (CONTRACTS §1), the traceback kept in a file
        if debug:
            raise
        import tempfile
        import traceback

        with tempfile.NamedTemporaryFile("w", prefix="kerf-crash-", suffix=".txt", delete=False) as f:
            traceback.print_exc(file=f)
        print(f"kerf: internal error: {type(e).__name__}: {e} (a fault in kerf, not in the input; "
              f"traceback in {f.name})", file=sys.stderr)
        return 1
    return 0 if status is None else int(status)


if __name__ == "__main__":
    sys.exit(main())
