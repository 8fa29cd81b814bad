"""The simulated cell as a process tree: `SimCell` runs the firmware sim port, its serial line, the cell
I/O device and the fault scenario, and leaves one complete plant trace behind.

    with SimCell(trace="out/trace.csv", speed="max", scenario="faults.toml", seed=0) as cell:
        send_file("job.nc", cell.port)          # pyserial opens cell.port (a pty)
        cell.cell_io                            # ("127.0.0.1", PORT) of the Modbus TCP cell I/O

Simulated time: scenario events fire when the firmware's trace reaches their time. While the trace
is quiet (the firmware writes rows only when something changes or moves), the cell's clock runs on
from the last row at wall-clock rate, so an event or an undo still comes while the machine waits.
A power loss kills the firmware and starts it again with the same non-volatile store; the trace of
each power-on is appended to the one before it, shifted to follow on in time, with one row of
state `Off` and power 0 at the moment the power went.
"""
import argparse
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from host.argtypes import sim_speed
from host.errors import InputError, MachineFault
from hil_sim.cellio import CellIOServer, CellSignals
from hil_sim.firmware import check_nvs_file, find_firmware
from hil_sim.relay import PtyRelay
from hil_sim.scenario import load_scenario

TRACE_HEADER = "t_s,x_mm,y_mm,z_mm,power,state"


class TraceClock:
    """Follows a growing trace file; `now()` is the simulated time of its last complete row (plus a
    wall-clock run-on while the trace is quiet) and `last` that row."""

    def __init__(self, path, offset=0.0, rate=1.0):
        self.path, self.offset, self.rate = Path(path), offset, rate
        self._fh = None
        self._partial = ""
        self.t = 0.0
        self.last = None
        self._seen_at = time.monotonic()

    def poll(self):
        if self._fh is None:
            try:
                self._fh = open(self.path, "r", encoding="ascii", errors="replace")
            except FileNotFoundError:
                return
        chunk = self._fh.read()
        if not chunk:
            return
        text = self._partial + chunk
        lines = text.split("\n")
        self._partial = lines.pop()
        for line in reversed(lines):
            fields = line.split(",")
            if len(fields) == 6 and fields[0] != "t_s":
                try:
                    self.t = float(fields[0])
                except ValueError:
                    continue
                self.last = fields
                self._seen_at = time.monotonic()
                break

    def now(self):
        return self.offset + self.t + self.rate * (time.monotonic() - self._seen_at)

    def close(self):
        if self._fh:
            self._fh.close()


class ControlChannel:
    """Text lines to the firmware's input control channel (`--control PATH`, a Unix stream socket the
    sim port creates). Each line is answered `ok t=<simulated seconds>` or `error: …`."""

    def __init__(self, path, timeout=5.0):
        self.path = Path(path)
        self.timeout = timeout
        self._sock = None
        self._buf = b""
        self._lock = threading.Lock()  # the scenario thread and the caller both send

    def _open(self):
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                s.settimeout(self.timeout)
                s.connect(str(self.path))
                self._sock = s
                return
            except OSError:
                s.close()
                if time.monotonic() > deadline:
                    raise MachineFault(f"{self.path}: the firmware's control channel did not answer") from None
                time.sleep(0.01)

    def send(self, line):
        """Send one line; returns (reply text, simulated time of the change or None)."""
        with self._lock:
            return self._send(line)

    def _send(self, line):
        if self._sock is None:
            self._open()
        try:
            self._sock.sendall((line.strip() + "\n").encode("ascii"))
            while b"\n" not in self._buf:
                chunk = self._sock.recv(4096)
                if not chunk:
                    raise OSError("closed")
                self._buf += chunk
        except OSError as e:
            self.close()
            raise MachineFault(f"{self.path}: control channel: {e}") from None
        reply, _, self._buf = self._buf.partition(b"\n")
        text = reply.decode("ascii", "replace").strip()
        if text.startswith("error"):
            raise MachineFault(f"firmware control channel refused {line!r}: {text}")
        t = next((float(w[2:]) for w in text.split() if w.startswith("t=")), None)
        return text, t

    def close(self):
        if self._sock is not None:
            self._sock.close()
        self._sock = None


class SimCell:
    """Context manager running the simulated cell; see the module docstring."""

    def __init__(self, trace=None, speed="max", scenario=None, seed=0, nvs=None, cell_io=True,
                 baud=115200, modbus_rtu=False, firmware=None, probe_plate_z=None, line_latency_ms=0.0):
        self.trace_path = Path(trace) if trace else None
        try:
            self.speed = sim_speed(str(speed))
        except argparse.ArgumentTypeError as e:
            raise InputError(None, "speed", str(e)) from None
        self.scenario = load_scenario(scenario)
        self.seed = self.scenario["seed"] if self.scenario["seed"] is not None else int(seed)
        self._nvs = Path(nvs) if nvs else None
        if self._nvs is not None:
            check_nvs_file(self._nvs)
        self._want_cell_io = cell_io
        self.baud = int(baud)
        self._want_modbus_rtu = modbus_rtu
        self._firmware = firmware
        self.probe_plate_z = probe_plate_z  # a probe plate on the bed: the probe closes at tool Z <= this
        self.line_latency_ms = float(line_latency_ms)  # an emulated USB-serial adapter (hil_sim.relay)
        self.port = self.modbus_rtu = self.cell_io = None
        self.control = self.clock = None  # the firmware's control channel and trace clock, once it has started
        self.signals = CellSignals()
        self.events = []          # (simulated time, what happened) — the cell's log of the scenario
        self._proc = None
        self._stderr_lines = []
        self._parts = []          # (trace part path, time offset, power-off row or None)
        self._stop = threading.Event()

    # --- start and stop --------------------------------------------------------------------
    def __enter__(self):
        self._dir = Path(tempfile.mkdtemp(prefix="kerf-sim-"))
        try:
            self._binary = Path(self._firmware) if self._firmware else find_firmware()
            self.nvs = self._nvs or self._dir / "nvs.bin"
            self.relay = PtyRelay(self._dir / "tty", seed=self.seed, latency_ms=self.line_latency_ms)
            self.port = self.relay.port
            self.port_link = str(self.relay.link)
            self._start_firmware(offset=0.0)
            if self._want_cell_io:
                self._cell_io_server = CellIOServer(self.signals)
                self.cell_io = self._cell_io_server.address
            self._runner = threading.Thread(target=self._run_scenario, name="scenario", daemon=True)
            self._runner.start()
        except BaseException:
            self._shutdown()
            raise
        return self

    def __exit__(self, *exc):
        self._shutdown()
        return False

    def _command(self, part):
        cmd = [str(self._binary), "--stdio", "--trace", str(part), "--speed", self.speed,
               "--baud", str(self.baud), "--nvs", str(self.nvs), "--control", str(self._control_path),
               "--plant", str(self._dir / "plant.txt")]  # the head stays put while the power is off
        if self._want_modbus_rtu:
            cmd.append("--modbus-pty")
        return cmd

    def _start_firmware(self, offset):
        part = self._dir / f"trace.{len(self._parts)}.csv"
        self._control_path = self._dir / f"control.{len(self._parts)}"
        self._parts.append([part, offset, None])
        try:
            self._proc = subprocess.Popen(self._command(part), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, bufsize=0, start_new_session=True)
        except OSError as e:
            raise MachineFault(f"{self._binary}: cannot start the firmware sim port: {e}") from None
        self._stderr_thread = threading.Thread(target=self._read_stderr, args=(self._proc,), daemon=True)
        self._stderr_thread.start()
        self.relay.attach(self._proc.stdin.fileno(), self._proc.stdout.fileno())
        self.clock = TraceClock(part, offset, rate=1.0 if self.speed == "max" else float(self.speed))
        self.control = ControlChannel(self._control_path)
        if self.probe_plate_z is not None:
            self.send_input(f"probe-plate {float(self.probe_plate_z):.4f}")
        if self._want_modbus_rtu:
            deadline = time.monotonic() + 5
            while self.modbus_rtu is None and time.monotonic() < deadline and self._proc.poll() is None:
                time.sleep(0.01)
        time.sleep(0.02)
        if self._proc.poll() is not None:
            self._stderr_thread.join(timeout=1)
            last = self._stderr_lines[-1] if self._stderr_lines else f"exit status {self._proc.returncode}"
            raise MachineFault(f"{self._binary}: firmware sim port exited at start: {last}")

    def _read_stderr(self, proc):
        for raw in proc.stderr:
            line = raw.decode("utf-8", "replace").rstrip()
            self._stderr_lines.append(line)
            if line.startswith("modbus-rtu:"):
                self.modbus_rtu = line.split(":", 1)[1].strip()

    def _stop_firmware(self, hard=False):
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if hard or self.control is None:  # no control channel: the first start failed
            self.relay.detach()
            proc.kill()
        else:
            _finish(proc, self.control)
            self.relay.detach()
        if self.control is not None:
            self.control.close()
        proc.wait()
        for f in (proc.stdin, proc.stdout, proc.stderr):
            try:
                f.close()
            except OSError:
                pass
        if self.clock is not None:
            self.clock.poll()
            self.clock.close()

    def _shutdown(self):
        self._stop.set()
        runner = getattr(self, "_runner", None)
        if runner is not None:
            runner.join(timeout=5)
        if self._proc is not None:
            self._stop_firmware()
        server = getattr(self, "_cell_io_server", None)
        if server is not None:
            server.close()
        relay = getattr(self, "relay", None)
        if relay is not None:
            relay.close()
        try:
            if self.trace_path is not None and self._parts:
                merge_trace_parts(self._parts, self.trace_path)
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)

    # --- what the scenario does ------------------------------------------------------------
    def now(self):
        """Simulated seconds since the cell started (across power losses)."""
        self.clock.poll()
        return self.clock.now()

    def send_input(self, line):
        """One line to the firmware's control channel, e.g. 'door 1', 'estop 1', 'limit x 1', 'reset';
        returns the simulated time at which it took effect (None if the reply had none)."""
        _, t = self.control.send(line)
        return None if t is None else t + self.clock.offset

    def power_loss(self, off_s=0.2):
        # The brown-out warning comes first (tool off, position saved), then the supply is gone.
        try:
            self.send_input("power-fail")
            self.clock.poll()   # the rows written out at the warning
        except Exception:
            pass  # a firmware that no longer answers simply loses its power
        t = self.clock.now()
        last = self.clock.last
        self._stop_firmware(hard=True)  # what it had not written out yet is lost, as in a real power cut
        if last is not None:
            self._parts[-1][2] = [f"{t - self.clock.offset:.6f}", *last[1:4], "0", "Off"]
        time.sleep(off_s)
        self._start_firmware(offset=t + off_s)
        return t

    def _apply(self, fault, undo=False):
        """Make the fault happen (or undo it); returns the simulated time it took effect."""
        kind = fault["kind"]
        on = "0" if undo else "1"
        t = None
        if kind == "serial-noise":
            rate = (0.0, 0.0) if undo else (fault.get("drop_rate", 0.0), fault.get("corrupt_rate", 0.0))
            self.relay.set_noise(*rate, direction=fault.get("direction", "both"))
        elif kind == "disconnect":
            (self.relay.plug_in if undo else self.relay.pull_out)()
            self.port = self.relay.port
        elif kind == "reset":
            t = self.send_input("reset")
        elif kind == "power-loss":
            t = self.power_loss(fault.get("off_s", 0.2))
        elif kind == "door-open":
            self.signals.set(door_closed=bool(undo))
            t = self.send_input(f"door {on}")
        elif kind == "estop":
            self.signals.set(estop_ok=bool(undo))
            t = self.send_input(f"estop {on}")
        elif kind == "limit":
            t = self.send_input(f"limit {fault['axis']} {on}")
        elif kind == "probe":
            t = self.send_input(f"probe {on}")
        elif kind == "modbus-silent":
            self.signals.set(answering=bool(undo))
        elif kind == "modbus-freeze":
            self.signals.set(heartbeat_frozen=not undo)
        elif kind == "extraction-fail":
            self.signals.set(extraction_failed=not undo)
        t = self.now() if t is None else t
        self.events.append((t, ("undo " if undo else "") + kind))
        return t

    def _run_scenario(self):
        pending = [(f["at"], 0, f) for f in self.scenario["faults"]]
        while pending and not self._stop.is_set():
            now = self.now()
            due = [p for p in pending if p[0] <= now]
            for item in sorted(due, key=lambda p: (p[0], p[1], p[2]["index"])):
                pending.remove(item)
                at, undo, fault = item
                took = now
                try:
                    took = self._apply(fault, undo=bool(undo))
                except MachineFault as e:
                    self.events.append((now, f"{fault['kind']} failed: {e}"))
                if not undo and "duration" in fault:
                    # from when it took effect: at full speed the firmware's clock can run seconds past `now`
                    # before the fault lands (a door opened at 6.45 s for a fault due at 4.0 s was closed again
                    # 2 ms later, before the host's 10 Hz cell I/O poll could see it)
                    pending.append((took + fault["duration"], 1, fault))
            self._stop.wait(0.002)


def _finish(proc, control):
    """Stop the sim port so that its trace is complete: `quit` on the control channel; if it is
    still running after that (seen while idle), end of stdin (it finishes motion, then exits);
    only then SIGTERM and SIGKILL (the trace may then lack its last rows)."""
    try:
        if proc.poll() is None:
            control.send("quit")
        proc.wait(timeout=0.5)
        return
    except (MachineFault, subprocess.TimeoutExpired):
        pass
    try:
        proc.stdin.close()
        proc.wait(timeout=5)
        return
    except (OSError, subprocess.TimeoutExpired):
        pass
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=3)
    except subprocess.TimeoutExpired:
        proc.kill()


def merge_trace_parts(parts, out_path):
    """Write the trace parts (path, time offset, power-off row) as one trace, atomically."""
    from host.fileio import atomic_path

    with atomic_path(out_path) as tmp, open(tmp, "w", encoding="ascii") as out:
        out.write(TRACE_HEADER + "\n")
        for path, offset, off_row in parts:
            try:
                fh = open(path, "r", encoding="ascii", errors="replace")
            except FileNotFoundError:
                continue
            with fh:
                for line in fh:
                    if not line.endswith("\n"):
                        break  # a row cut short when the process died
                    line = line.rstrip("\n")
                    if not line or line.startswith("t_s"):
                        continue
                    if offset:
                        t, _, rest = line.partition(",")
                        try:
                            line = f"{float(t) + offset:.6f},{rest}"
                        except ValueError:
                            continue
                    out.write(line + "\n")
            if off_row is not None:
                t = float(off_row[0]) + offset
                out.write(",".join([f"{t:.6f}", *off_row[1:]]) + "\n")
