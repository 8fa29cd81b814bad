"""The three ways a kerf command can fail, and the exit status of each (CONTRACTS §1), and `warn` for what is off
but not fatal.

Raise these instead of printing and exiting: `host.cli.main` turns them into one
line on stderr and the right exit status, and output written through
`host.fileio` is never left half-written.
"""
import sys


def warn(file, place, problem):
    """One line on stderr, `kerf: warning: FILE: PLACE: PROBLEM`, for input kerf goes on without (the command still
    succeeds)."""
    parts = [str(p) for p in (file, place) if p not in (None, "")]
    print("kerf: warning: " + ": ".join([*parts, problem]), file=sys.stderr)


class KerfError(Exception):
    exit_code = 1


class InputError(KerfError):
    """Bad input or usage: exit 2, one line naming the file, the place and the problem."""

    exit_code = 2

    def __init__(self, file, place, problem):
        self.file, self.place, self.problem = (str(file) if file is not None else None), place, problem
        super().__init__(self.line())

    def line(self):
        parts = [p for p in (self.file, self.place) if p not in (None, "")]
        return ": ".join([*map(str, parts), self.problem])


class JobFailed(KerfError):
    """The job ran but failed (verification failed, alarm, no dissection within limits): exit 1."""

    exit_code = 1


class MachineFault(KerfError):
    """Machine or link fault, raised only after the machine was brought to a safe stop: exit 3."""

    exit_code = 3
