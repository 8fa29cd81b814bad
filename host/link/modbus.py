"""Running a job through the controller's Modbus G-code mailbox (docs/modbus.md).

`--modbus URL` with URL `rtu:///dev/pts/N?baud=19200&unit=1` (serial RTU, e.g. the sim's
`modbus-rtu:` pty) or `tcp://HOST:PORT?unit=1` (a gateway). Each line is written with its
length and a new sequence number in one FC16 frame; the answer (0 = ok, N = error:N) is
read back from the input registers. Re-writing an unanswered sequence number does not run
the line twice, so a write whose reply was lost is simply repeated.
"""
import time
from urllib.parse import parse_qs, urlparse

from host.errors import InputError, JobFailed, MachineFault
from host.link.codes import describe

REG_STATE, REG_ALARM, REG_SEQ_DONE, REG_RESULT = 0, 2, 27, 28
HOLD_SEQ = 100
PENDING = 0xFFFF
STATES = ["Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep"]


def _query_int(url, q, key, default, lowest, highest):
    try:
        v = int(q.get(key, default))
    except ValueError:
        v = None
    if v is None or not lowest <= v <= highest:
        raise InputError(url, key, f"expected an integer from {lowest} to {highest}, got {q.get(key)!r}")
    return v


def parse_url(url):
    u = urlparse(url)
    q = {k: v[-1] for k, v in parse_qs(u.query).items()}
    unit = _query_int(url, q, "unit", 1, 0, 247)  # Modbus addresses 1–247 (0 broadcasts)
    if u.scheme == "rtu":
        if not u.path:
            raise InputError(url, None, "an rtu URL names a serial device: rtu:///dev/ttyUSB0?baud=19200")
        # 8E1 is Modbus RTU's default; a pseudo-terminal has no parity to set
        parity = q.get("parity", "N" if u.path.startswith("/dev/pts/") else "E")
        return {"kind": "rtu", "port": u.path, "baud": _query_int(url, q, "baud", 19200, 50, 4_000_000),
                "parity": parity, "unit": unit}
    if u.scheme == "tcp":
        try:
            port = u.port
        except ValueError:  # urllib's own complaint about tcp://host:abc
            port = None
        if not u.hostname or not port:
            raise InputError(url, None, "a tcp URL names host and port: tcp://127.0.0.1:502")
        return {"kind": "tcp", "host": u.hostname, "port": port, "unit": unit}
    raise InputError(url, None, "unknown Modbus URL scheme (expected rtu:// or tcp://)")


def open_client(url, timeout=1.0):
    from pymodbus.client import ModbusSerialClient, ModbusTcpClient

    cfg = parse_url(url)
    if cfg["kind"] == "rtu":
        import os
        if not os.path.exists(cfg["port"]):
            raise InputError(cfg["port"], None, "no such serial port")
        client = ModbusSerialClient(cfg["port"], baudrate=cfg["baud"], parity=cfg["parity"], timeout=timeout,
                                    retries=2)
    else:
        client = ModbusTcpClient(cfg["host"], port=cfg["port"], timeout=timeout, retries=2)
    if not client.connect():
        raise InputError(url, None, "Modbus endpoint refused the connection")
    return client, cfg["unit"]


def _check(resp, what):
    if resp is None or resp.isError():
        raise MachineFault(f"Modbus {what} failed: {resp}")
    return resp


def encode_line(text):
    data = text.encode("ascii")
    if len(data) > 127:
        raise InputError(None, None, f"line too long for the Modbus mailbox ({len(data)} > 127 bytes): {text!r}")
    padded = data + (b"\0" if len(data) % 2 else b"")
    return [len(data)] + [(padded[i] << 8) | padded[i + 1] for i in range(0, len(padded), 2)]


def send_line(client, unit, seq, text, timeout=30.0):
    """Submit one line through the mailbox and wait for its answer: 'ok' or 'error:N'."""
    regs = [seq] + encode_line(text)
    deadline = time.monotonic() + timeout
    while True:
        r = client.write_registers(HOLD_SEQ, regs, device_id=unit)
        if r is not None and not r.isError():
            break
        code = getattr(r, "exception_code", None)
        if code == 1:
            raise MachineFault("the controller refuses remote control over Modbus (set $40=1 to allow it)")
        if time.monotonic() > deadline:
            raise MachineFault(f"Modbus mailbox did not take line {text!r}: {r}")
        time.sleep(0.01)  # busy (exception 4: previous line pending) — try again
    while time.monotonic() < deadline:
        r = _check(client.read_input_registers(REG_SEQ_DONE, count=2, device_id=unit), "mailbox read")
        done, result = r.registers
        if done == seq and result != PENDING:
            return "ok" if result == 0 else f"error:{result}"
        time.sleep(0.005)
    raise MachineFault(f"Modbus mailbox: no answer to line {text!r} within {timeout:g} s")


def machine_state(client, unit):
    r = _check(client.read_input_registers(REG_STATE, count=3, device_id=unit), "state read")
    state, sub, alarm = r.registers
    return (STATES[state] if state < len(STATES) else f"state {state}"), alarm


def stream_modbus(url, lines, progress=None, idle_timeout=600.0):
    """Run [(key, text)] through the mailbox, stop on error or alarm, wait for Idle."""
    client, unit = open_client(url)
    t0 = time.monotonic()
    try:
        r = _check(client.read_input_registers(REG_SEQ_DONE, count=1, device_id=unit), "mailbox read")
        seq = r.registers[0]
        for n, (key, text) in enumerate(lines, 1):
            seq = (seq + 1) % 0xFFFF or 1
            answer = send_line(client, unit, seq, text)
            if answer != "ok":
                client.write_coil(1, True, device_id=unit)  # feed hold
                client.write_coil(2, True, device_id=unit)  # soft reset: tool off, motion stopped
                raise JobFailed(f"{url}: line {n} ({text}) was rejected: {describe(answer)}; job stopped")
            state, alarm = machine_state(client, unit)
            if state == "Alarm":
                raise JobFailed(f"{url}: controller alarm {describe(f'ALARM:{alarm}')}; job stopped")
            if progress:
                progress(n, len(lines), {"state": state})
        deadline = time.monotonic() + idle_timeout
        while time.monotonic() < deadline:
            state, alarm = machine_state(client, unit)
            if state == "Idle":
                return len(lines), time.monotonic() - t0
            if state == "Alarm":
                raise JobFailed(f"{url}: controller alarm {describe(f'ALARM:{alarm}')} at the end of the job")
            time.sleep(0.1)
        raise MachineFault(f"{url}: controller did not reach Idle within {idle_timeout:g} s")
    finally:
        client.close()
