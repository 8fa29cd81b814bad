"""The cell's interlocks as a second line of defence (docs/cell-io.md).

Before a job: every signal good, or the job does not start. While cutting, a monitor
thread polls the cell at 10 Hz: door opened or extraction stopped → feed hold; e-stop →
soft reset; a device that stops answering or whose heartbeat freezes for 1 s → feed hold.
The firmware's own door and e-stop inputs stay the primary interlock.
"""
import threading
import time
from dataclasses import dataclass, field

from host.errors import InputError, JobFailed

SIGNALS = ["door closed", "e-stop chain healthy", "extraction running", "air-assist pressure", "chiller"]


def connect_cell(addr, timeout=1.0):
    from pymodbus.client import ModbusTcpClient

    host, _, port = addr.rpartition(":")
    if not host or not port.isdigit():
        raise InputError(addr, None, "cell address must be HOST:PORT")
    client = ModbusTcpClient(host, port=int(port), timeout=timeout, retries=1)
    if not client.connect():
        raise InputError(addr, None, "cell I/O endpoint refused the connection")
    return client


def read_cell(client, unit=1):
    """{'inputs': [5 bools], 'heartbeat': int, 'pressure_kpa', 'flow_lpm', 'temp_c'}, or None when it does not answer."""
    try:
        di = client.read_discrete_inputs(0, count=5, device_id=unit)
        ir = client.read_input_registers(0, count=4, device_id=unit)
        if di is None or ir is None or di.isError() or ir.isError() or len(di.bits) < 5 or len(ir.registers) < 4:
            return None  # a late or short answer counts as no answer
        p, flow, temp, beat = ir.registers[:4]
        return {"inputs": [bool(b) for b in di.bits[:5]], "heartbeat": beat, "pressure_kpa": p,
                "flow_lpm": flow / 100, "temp_c": temp / 10}
    except Exception:
        return None


def problems(reading, need_air=True, need_chiller=False):
    if reading is None:
        return ["cell I/O does not answer"]
    want = [True, True, True, need_air, need_chiller]
    return [SIGNALS[i] + " is not good" for i, (ok, w) in enumerate(zip(reading["inputs"], want)) if w and not ok]


def preflight(addr, need_air=True, need_chiller=False):
    client = connect_cell(addr)
    try:
        bad = problems(read_cell(client), need_air, need_chiller)
    finally:
        client.close()
    if bad:
        raise JobFailed(f"cell {addr}: job not started: " + "; ".join(bad))


@dataclass
class CellMonitor:
    """Polls the cell while a job runs and acts on the controller link (host.link.grbl.Link)."""

    addr: str
    link: object
    need_air: bool = True
    need_chiller: bool = False
    period_s: float = 0.1
    stale_s: float = 1.0
    auto_resume_s: float | None = None  # cycle start once the cell has been good this long after a hold
    events: list = field(default_factory=list)
    estop: bool = False
    failed: bool = False
    announce: object = None  # announce(text) as each event happens (kerf send: the progress display's note)

    def __post_init__(self):
        self._stop = threading.Event()
        self._client = connect_cell(self.addr)
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def log(self, kind, detail):
        self.events.append((time.time(), kind, detail))
        if self.announce is not None:
            self.announce(f"cell: {kind}: {detail}")

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)
        self._client.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _loop(self):
        from host.link.grbl import SAFETY_DOOR
        try:
            self._watch()
        except Exception as e:  # the monitor must not vanish while the job runs: hold and say why
            self.log("hold", f"cell monitor failed ({e!r}): safety door hold")
            self.failed = True
            try:
                self.link.write(SAFETY_DOOR)
            except Exception:
                pass

    def _watch(self):
        from host.link.grbl import CYCLE_START, FEED_HOLD, SAFETY_DOOR, SOFT_RESET

        last_beat, beat_time = None, time.monotonic()
        held = False
        we_held = False  # an operator's own feed hold is never resumed by the monitor
        clear_since = None
        while not self._stop.is_set():
            r = read_cell(self._client)
            now = time.monotonic()
            if r is not None and r["heartbeat"] != last_beat:
                last_beat, beat_time = r["heartbeat"], now
            stale = now - beat_time > self.stale_s
            if r is None or stale or not (r["inputs"][0] and r["inputs"][2]):
                clear_since = None
            if r is not None and not r["inputs"][1]:
                if not self.estop:
                    self.estop = True
                    self.log("e-stop", "cell e-stop chain opened: soft reset")
                    self.link.write(SOFT_RESET)
            elif r is None or stale or not r["inputs"][0] or not r["inputs"][2]:
                if not held:
                    why = "cell I/O stopped answering" if r is None else "cell I/O heartbeat frozen" if stale else \
                        "door opened" if not r["inputs"][0] else "extraction stopped"
                    # a door we see open (or cannot see) puts the beam out at once; a feed hold lets an M4 cut
                    # go on to the stop, so that it leaves no gap, which is what stopped extraction allows
                    door = r is None or stale or not r["inputs"][0]
                    self.log("hold", why + (": safety door hold" if door else ": feed hold"))
                    self.link.write(SAFETY_DOOR if door else FEED_HOLD)
                    held = we_held = True
            elif held:
                self.log("clear", "cell signals good again" + ("" if self.auto_resume_s is not None
                                                              else " (resume with cycle start)"))
                held = False
                clear_since = now
            elif self.auto_resume_s is not None and not self.estop:
                # the firmware's own door input may have held the job while we saw nothing wrong
                state = (self.link.status or {}).get("state")
                ours = state == "Door" or (state == "Hold" and we_held)
                if clear_since is None and ours:
                    clear_since = now
                if clear_since is not None and now - clear_since >= self.auto_resume_s:
                    if ours:
                        self.log("resume", "cycle start after the interlock cleared")
                        self.link.write(CYCLE_START)
                        we_held = False
                    clear_since = None
            self._stop.wait(self.period_s)


def cell_monitor(cell, link, need_air, auto_resume_s, progress):
    """The monitor a job (or its resume) runs under: a CellMonitor of `cell`, its events announced on the progress
    display as they happen, or a do-nothing context without a cell."""
    import contextlib

    if not cell:
        return contextlib.nullcontext()
    return CellMonitor(cell, link, need_air=need_air, auto_resume_s=auto_resume_s,
                       announce=getattr(progress, "note", None))
