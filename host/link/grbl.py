"""Streaming G-code to a GRBL 1.1 controller over a serial line (real or pseudo-terminal).

Character counting (GRBL's recommended streaming protocol): the sender keeps track of
how many bytes of unacknowledged lines sit in the controller's receive buffer and sends
the next line only when it fits. Real-time bytes (`?`, `!`, `~`, 0x18) bypass the buffer
and are not counted. Any `error:N` or `ALARM:N` stops the job: feed hold then soft
reset, which in GRBL turns the tool off and stops motion at once.
"""
import collections
import re
import select
import threading
import time
from dataclasses import dataclass, field

from host.errors import InputError, JobFailed, MachineFault
from host.link.codes import describe

RX_BUFFER = 128
SOFT_RESET = b"\x18"
FEED_HOLD = b"!"
SAFETY_DOOR = b"\x84"  # GRBL 1.1's door command: a hold with the tool off at once (a feed hold cuts an M4 move to the stop)
CYCLE_START = b"~"
STATUS = b"?"

_COMMENT = re.compile(r"\([^)]*\)|;.*$")
STATES = frozenset(("Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep", "Tool"))
REALTIME_BYTES = frozenset(b.decode() for b in (SOFT_RESET, FEED_HOLD, CYCLE_START, STATUS))


def clean_line(raw):
    """A G-code line as sent: comments and white space removed, upper case ('' to skip)."""
    return _COMMENT.sub("", raw).replace(" ", "").replace("\t", "").strip().upper()


def program_lines(text, source="program", rx_size=RX_BUFFER):
    """The lines of a G-code program to send, with their 1-based source line numbers.

    A line that cannot fit in the controller's receive buffer is refused before anything is sent."""
    out = []
    for n, raw in enumerate(text.splitlines(), 1):
        line = clean_line(raw)
        if not line:
            continue
        rt = next((c for c in line if c in REALTIME_BYTES or ord(c) < 0x20), None)
        if rt is not None:
            # GRBL acts on a real-time byte the moment it arrives, wherever it sits in the stream: a `!` in a
            # program held the feed and the sender waited for ever
            raise InputError(source, f"line {n}", f"real-time or control byte {rt!r} in a program line")
        if len(line) + 1 > rx_size:
            raise InputError(source, f"line {n}", f"{len(line) + 1} bytes with its newline, longer than the "
                             f"controller's {rx_size}-byte receive buffer")
        out.append((n, line))
    return out


def parse_status(text):
    """'<Run|MPos:1.000,2.000,0.000|FS:500,800>' -> {'state': 'Run', 'MPos': [1.0, 2.0, 0.0], 'FS': [...], ...}."""
    body = text.strip()[1:-1]
    parts = body.split("|")
    status = {"state": parts[0].split(":")[0], "substate": parts[0].partition(":")[2] or None}
    for p in parts[1:]:
        key, _, val = p.partition(":")
        try:
            status[key] = [float(v) for v in val.split(",")] if val else []
        except ValueError:
            status[key] = val
    return status


def open_serial(port, baud=115200):
    import serial

    try:
        return serial.Serial(port, baudrate=baud, timeout=0.05, write_timeout=5, exclusive=True)
    except serial.SerialException as e:
        msg = str(e)
        if "No such file" in msg or "could not open" in msg and "Errno 2" in msg:
            raise InputError(port, None, "no such serial port") from None
        if "busy" in msg.lower() or "Errno 16" in msg or "lock" in msg.lower():
            raise InputError(port, None, "serial port is busy (another program has it open)") from None
        raise InputError(port, None, f"cannot open serial port: {msg}") from None


@dataclass
class Link:
    """An open serial line to a GRBL controller, read by whoever waits on it.

    There is no reader thread: `next_response` and `poll_status` read what has arrived
    (select on the port, then everything waiting) and split it into lines, so an `ok`
    reaches the streamer with no thread hand-off — that latency is what character counting
    must hide. Status reports go to `status` (latest) and are not queued with the other
    responses. `write` is safe from another thread (the cell monitor)."""

    ser: object
    name: str = "controller"
    responses: collections.deque = field(default_factory=collections.deque)
    status: dict | None = None
    status_time: float = 0.0
    welcome: str | None = None
    info: dict | None = None
    raw_tail: bytes = b""
    log: list = field(default_factory=list)
    last_rx: float = field(default_factory=time.monotonic)
    _buf: bytes = b""
    _write_lock: threading.Lock = field(default_factory=threading.Lock)

    def pump(self, timeout):
        """Read what the controller sent, waiting up to `timeout` for the first byte."""
        try:
            ready, _, _ = select.select([self.ser.fileno()], [], [], max(timeout, 0.0))
            if not ready:
                return False
            chunk = self.ser.read(self.ser.in_waiting or 1)
        except (OSError, ValueError, TypeError) as e:  # the device went away
            raise MachineFault(f"{self.name}: serial link lost: {e}") from None
        except Exception as e:  # pyserial's SerialException
            raise MachineFault(f"{self.name}: serial link lost: {e}") from None
        if not chunk:
            return False
        self.last_rx = time.monotonic()
        self.raw_tail = (self.raw_tail + chunk)[-40:]
        self._buf += chunk
        while b"\n" in self._buf:
            raw, self._buf = self._buf.split(b"\n", 1)
            line = raw.decode("ascii", "replace").strip()
            if line:
                self._dispatch(line)
        return True

    def _dispatch(self, line):
        if line.startswith("<") and line.endswith(">"):
            st = parse_status(line)
            if st["state"] in STATES and isinstance(st.get("MPos", st.get("WPos")), list):
                self.status = st
                self.status_time = time.monotonic()
            # else a report damaged on the line ("<Ile|…"): not the controller's state, and no answer either
            return
        self.log.append(line)
        if line.startswith("Grbl "):
            self.welcome = line
        self.responses.append(line)

    def write(self, data):
        try:
            with self._write_lock:
                self.ser.write(data)
        except Exception as e:
            raise MachineFault(f"{self.name}: serial write failed: {e}") from None

    def next_response(self, timeout):
        """The next line that is not a status report, or None after `timeout` seconds."""
        deadline = time.monotonic() + timeout
        while not self.responses:
            left = deadline - time.monotonic()
            if left < 0:
                return None
            self.pump(left)
        return self.responses.popleft()

    def poll_status(self, timeout=1.0):
        """Ask for a status report and wait for a fresh one (other lines stay queued)."""
        asked = time.monotonic()
        self.write(STATUS)
        deadline = asked + timeout
        while self.status_time < asked:
            left = deadline - time.monotonic()
            if left < 0:
                return None
            self.pump(left)
        return self.status

    def close(self):
        try:
            self.ser.close()
        except Exception:
            pass


def connect(port, baud=115200, timeout=5.0):
    """Open the port and make sure a GRBL 1.1 controller answers; returns a Link."""
    ser = open_serial(port, baud)
    ser.reset_input_buffer()  # answers to a sender that went away are not ours
    link = Link(ser, name=str(port))
    try:
        handshake(link, timeout)
    except BaseException:
        link.close()
        raise
    return link


def handshake(link, timeout=5.0):
    """Make sure a GRBL 1.1 controller answers, without resetting it (it may be mid-job).

    A board that resets when the port opens greets with its welcome line; one that was
    already running answers `?` with a status report. Either way, once it is Idle or in
    Alarm, `$I` gives its version and (GRBL 1.1) `[OPT:…,blocks,rx]`: the receive-buffer
    size used for character counting and the planner size used by the journal.
    Fills link.info = {'welcome', 'version', 'rx_size', 'planner_blocks'} and returns it."""
    deadline = time.monotonic() + timeout
    info = {"welcome": None, "version": None, "rx_size": RX_BUFFER, "planner_blocks": None}
    next_ask = time.monotonic() + 0.3
    asked_info = False
    while time.monotonic() < deadline:
        if time.monotonic() >= next_ask:
            link.write(STATUS)
            next_ask = time.monotonic() + 1.0
        line = link.next_response(0.05)
        if line is not None:
            if line.startswith("Grbl "):
                info["welcome"] = line
                if not line.startswith("Grbl 1.1"):
                    raise InputError(link.name, "welcome line", f"controller is {line!r}, expected GRBL 1.1")
            elif line.startswith("[VER:"):
                info["version"] = line[5:-1]
            elif line.startswith("[OPT:"):
                fields = line[5:-1].split(",")
                if len(fields) >= 3 and fields[1].strip().isdigit() and fields[2].strip().isdigit():
                    info["planner_blocks"], info["rx_size"] = int(fields[1]), int(fields[2])
            elif asked_info and (line == "ok" or line.startswith("error:")):
                link.info = info
                return info
            continue
        if link.status is not None and not asked_info and link.status["state"] in ("Idle", "Alarm", "Sleep"):
            link.write(b"$I\n")
            asked_info = True
        elif link.status is not None and link.status["state"] not in ("Idle", "Alarm", "Sleep") and not asked_info:
            link.info = info  # busy (a job is running): we keep the defaults
            return info
    if link.status is not None or info["welcome"]:
        link.info = info
        return info
    if link.log or link.raw_tail:
        said = link.log[-1] if link.log else link.raw_tail.decode("ascii", "replace")
        raise InputError(link.name, None, f"device does not speak GRBL (it said {said!r})")
    raise MachineFault(f"{link.name}: no answer from the controller within {timeout:g} s")


@dataclass
class StreamResult:
    lines_sent: int
    lines_acked: int
    seconds: float
    final_status: dict | None


def safe_stop(link):
    """Feed hold, then soft reset: the controller turns the tool off and stops motion."""
    try:
        link.write(FEED_HOLD)
        time.sleep(0.05)
        link.write(SOFT_RESET)
    except MachineFault:
        pass


def is_setting_line(text):
    """`$N=v` and other `$` commands: GRBL writes EEPROM for these, so they go one at a time."""
    return text.startswith("$") and not text.startswith("$J=")


LOST_ANSWER_S = 3.0  # Idle this long after the last line sent and the last answer, with lines unanswered: lost
_DWELL = re.compile(r"G0*4(?![0-9.])")
_DWELL_P = re.compile(r"P(\d*\.?\d+)")


def dwell_seconds(text):
    """G4's P (GRBL: seconds) in a cleaned line, else 0: a dwell keeps the controller Idle before its `ok`."""
    if not _DWELL.search(text):
        return 0.0
    m = _DWELL_P.search(text)
    return float(m.group(1)) if m else 0.0


def stream(link, lines, rx_size=RX_BUFFER, poll_hz=5.0, progress=None, response_timeout=60.0, idle_timeout=600.0,
           send_response=False, journal=None, silence_timeout=5.0, source=None):
    """Stream (key, text) pairs with character counting; wait for Idle at the end.

    `key` is the line's index in the job (its journal key), or None for lines the sender adds
    (a resume preamble). With `send_response` each line waits for its answer before the next
    is sent (slower, but works with any controller); `$` lines are always sent that way.
    `journal` (host.link.journal.Journal) records every job line's state so that an
    interrupted job can be resumed.
    A controller that sends nothing at all — not even status reports — for `silence_timeout`
    seconds is taken as a lost link (the cable, or the controller's power).
    `source`: (job file, its line number per key), so that a rejected line is named where the user can find it.
    Raises JobFailed on error:N / ALARM:N (after a safe stop), MachineFault on a lost link or when the sender is
    interrupted (Ctrl-C, SIGTERM): the controller had gone on cutting with no one watching, so it is stopped too."""
    try:
        return _stream(link, lines, rx_size, poll_hz, progress, response_timeout, idle_timeout, send_response,
                       journal, silence_timeout, source)
    except KeyboardInterrupt:
        if journal:
            journal.flush()
        if hold_on_interrupt(link):
            raise MachineFault(f"{link.name}: the sender was interrupted; the machine is held (feed hold, tool off) "
                               "— kerf send --resume continues the job, a reset abandons it") from None
        raise MachineFault(f"{link.name}: the sender was interrupted; the machine was stopped (feed hold, then "
                           "reset: tool off) — resume with kerf send --resume") from None


def hold_on_interrupt(link, timeout=3.0):
    """Feed hold, and wait for the hold to complete (Hold:0): motion stopped, the beam off (firmware/core/protocol.c),
    the planner's lines kept, so a resume's cycle start finishes them and the job goes on from the end of the last
    line sent: a reset would stop the head mid-line, where a later line's path may pass too (the resume had then
    skipped five lines).  False, after safe_stop, when the hold does not complete."""
    try:
        link.write(FEED_HOLD)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            st = link.poll_status(0.5)
            if st and st.get("state") == "Hold" and st.get("substate") == "0":
                return True
            if st and st.get("state") == "Idle":  # nothing was left to hold
                return True
    except (MachineFault, KeyboardInterrupt):
        pass
    safe_stop(link)
    return False


def _stream(link, lines, rx_size, poll_hz, progress, response_timeout, idle_timeout, send_response, journal,
            silence_timeout, source):
    """stream's work, without its stop on an interrupt."""
    t0 = time.monotonic()
    link.last_rx = t0
    in_flight = []  # (key, byte count, text) of lines sent but not yet answered
    used = 0
    sent = acked = 0
    next_poll = t0
    period = 1.0 / poll_hz if poll_hz > 0 else None
    last_answer = last_sent = time.monotonic()
    shown_state = None  # the state the progress display last got
    idle_since = None  # the first status report of an unbroken run of Idle ones after the last line and answer
    i = 0
    while i < len(lines) or in_flight:
        batch = []
        while i < len(lines) and used + len(lines[i][1]) + 1 <= rx_size:
            key, text = lines[i]
            one_at_a_time = send_response or is_setting_line(text)
            if (in_flight or batch) and one_at_a_time:
                break
            batch.append(lines[i])
            in_flight.append((key, len(text) + 1, text))
            used += len(text) + 1
            i += 1
            if one_at_a_time:
                break
        if batch:
            if journal:
                journal.mark_sent([k for k, _ in batch if k is not None])
            link.write(b"".join(t.encode("ascii") + b"\n" for _, t in batch))
            sent += len(batch)
            last_sent = time.monotonic()
        now = time.monotonic()
        if period and now >= next_poll:
            link.write(STATUS)
            next_poll = now + period
            if journal and link.status:
                journal.note_status(link.status)
            if progress and link.status and link.status.get("state") != shown_state:
                # a held job gets no answers, and the display had kept showing Run
                shown_state = link.status.get("state")
                progress(acked, len(lines), link.status)
        line = link.next_response(0.02)
        if line is None:
            if period and time.monotonic() - link.last_rx > silence_timeout:
                safe_stop(link)  # in case only our direction of the line still works
                raise MachineFault(f"{link.name}: nothing heard from the controller for {silence_timeout:g} s "
                                   f"(cable or power lost?); {acked} of {len(lines)} lines acknowledged — "
                                   "resume with kerf send --resume")
            calm = max(last_answer, last_sent)
            if in_flight and link.status and link.status.get("state") == "Idle" and link.status_time > calm:
                idle_since = idle_since if idle_since is not None and idle_since > calm else link.status_time
            else:
                idle_since = None
            if idle_since is not None and time.monotonic() - idle_since > \
                    LOST_ANSWER_S + sum(dwell_seconds(t) for _, _, t in in_flight):
                # an Idle controller has parsed everything it received: these answers (or the lines' ends) were lost
                # on the line; it had waited the full response_timeout and said the controller stopped answering
                safe_stop(link)
                raise MachineFault(f"{link.name}: the controller is Idle but {len(in_flight)} line(s) sent were never "
                                   "answered (answers or line ends lost on the serial line: noise or a bad cable?); "
                                   f"{acked} of {len(lines)} lines acknowledged — check the cut, then resume with "
                                   "kerf send --resume")
            if in_flight and time.monotonic() - last_answer > response_timeout and \
                    (link.status is None or link.status.get("state") not in ("Run", "Hold", "Door", "Jog")):
                safe_stop(link)
                raise MachineFault(f"{link.name}: controller stopped answering "
                                   f"(no response for {response_timeout:g} s); machine stopped")
            continue
        last_answer = time.monotonic()
        if line == "ok" or line.startswith("error:"):
            key, size, text = in_flight.pop(0)
            used -= size
            acked += 1
            if journal and key is not None:
                journal.mark_acked(key)
            if line.startswith("error:"):
                safe_stop(link)
                if key is None:
                    where = f"{link.name}: a line the sender added "
                elif source is not None:
                    where = f"{source[0]}: line {source[1][key]} "
                else:
                    where = f"{link.name}: line {key + 1} of the program "
                raise JobFailed(f"{where}({text}) was rejected by the controller at {link.name}: {describe(line)}; "
                                "job stopped")
            if progress:
                progress(acked, len(lines), link.status)
        elif line.startswith("ALARM:"):
            _record_alarm(journal, line)
            safe_stop(link)
            raise JobFailed(f"{link.name}: controller alarm {describe(line)}; job stopped")
        elif line.startswith("Grbl "):
            raise MachineFault(f"{link.name}: controller reset during the job (welcome line {line!r}); "
                               f"{acked} of {len(lines)} lines acknowledged")
    final = wait_idle(link, idle_timeout, poll_hz, journal)
    if journal:
        journal.mark_all_done()
    return StreamResult(sent, acked, time.monotonic() - t0, final)


def _record_alarm(journal, line):
    """A resume must know: after ALARM:1 or 3 GRBL cannot vouch for its position (host.link.resume)."""
    if journal:
        journal.set_meta("alarm", line)
        journal.flush()


def wait_idle(link, timeout=600.0, poll_hz=5.0, journal=None):
    """Poll until the controller reports Idle (all motion done); raise on an alarm (recorded in `journal`)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = link.poll_status(timeout=1.0)
        while True:  # responses that arrive while waiting (alarms) end the wait
            line = link.next_response(0)
            if line is None:
                break
            if line.startswith("ALARM:"):
                _record_alarm(journal, line)
                safe_stop(link)  # as mid-job: a critical alarm (a hard limit) answers nothing until a reset
                raise JobFailed(f"{link.name}: controller alarm {describe(line)} at the end of the job")
        if st and st["state"] in ("Idle", "Check"):  # in check mode nothing moves: answered is done
            return st
        if st and st["state"] == "Alarm":
            safe_stop(link)
            raise JobFailed(f"{link.name}: controller in Alarm at the end of the job")
        time.sleep(1.0 / poll_hz if poll_hz > 0 else 0.1)
    safe_stop(link)
    raise MachineFault(f"{link.name}: controller did not reach Idle within {timeout:g} s; machine stopped")
