"""The progress display of `kerf send`: lines, percent, elapsed, ETA, machine state and position."""
import re
import sys
import time

_ESTIMATE = re.compile(r"(?i)estimated(?: job)? time[^0-9]*([\d.]+)\s*(s|sec|seconds|min)?")


def estimate_seconds(gcode_text):
    """The job's estimated run time from the G-code header comment, or None."""
    for line in gcode_text.splitlines()[:40]:
        m = _ESTIMATE.search(line)
        if m:
            v = float(m.group(1))
            return v * 60 if (m.group(2) or "s").startswith("min") else v
    return None


class ProgressBar:
    """A rich progress bar on stderr (or nothing when `quiet`)."""

    def __init__(self, total_lines, estimate_s=None, quiet=False):
        self.total = total_lines
        self.estimate = estimate_s
        self.t0 = time.monotonic()
        self.quiet = quiet
        self._progress = None
        self._state = None  # the controller state last shown

    def _start(self):
        if self._progress is None and not self.quiet:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(TextColumn("{task.completed}/{task.total} lines"), BarColumn(),
                                      TextColumn("{task.percentage:>5.1f}%"), TimeElapsedColumn(),
                                      TextColumn("ETA {task.fields[eta]}"), TextColumn("{task.fields[machine]}"),
                                      console=Console(file=sys.stderr), transient=False)
            self._task = self._progress.add_task("send", total=self.total, eta="?", machine="")
            self._progress.start()
        return self._progress

    def eta(self, done):
        elapsed = time.monotonic() - self.t0
        if self.estimate:
            return max(self.estimate - elapsed, 0.0)
        return elapsed / done * (self.total - done) if done else None

    WAITING = {"Hold": "held (feed hold): cycle start resumes", "Door": "safety door: close it, then cycle start",
               "Alarm": "in alarm"}

    def note(self, text):
        """One line on stderr, above the bar while it runs (the cell monitor's events, as they happen)."""
        if self._progress is not None:
            self._progress.console.print(text, markup=False, highlight=False)
        else:
            print(text, file=sys.stderr, flush=True)

    def __call__(self, done, total, status):
        state = (status or {}).get("state")
        if self.quiet and state != self._state:
            # no bar to show it: a job that stops and waits says so, and says when it goes on
            if state in self.WAITING:
                self.note(f"controller {self.WAITING[state]} (line {done} of {total})")
            elif self._state in self.WAITING and state == "Run":
                self.note("controller running again")
        self._state = state
        if self._start() is None:
            return
        eta = self.eta(done)
        machine = ""
        if status:
            pos = status.get("MPos") or status.get("WPos")
            machine = status.get("state", "")
            if pos:
                machine += " X%.2f Y%.2f Z%.2f" % tuple(pos[:3])
        self._progress.update(self._task, completed=done, eta="?" if eta is None else f"{eta:.0f}s", machine=machine)

    def close(self):
        if self._progress is not None:
            self._progress.stop()
