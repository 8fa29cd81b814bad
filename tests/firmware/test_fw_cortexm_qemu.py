"""The Cortex-M image (firmware/ports/cortex-m, STM32F405): it builds within its budget
(128 KiB flash, 32 KiB RAM), its vector table is sane, and it boots under
qemu-system-arm -M netduinoplus2, answering on the emulated USART1 (serial0) and, as a
Modbus RTU slave, on USART2 (serial1, a pty here)."""
import os
import re
import select
import shutil
import struct
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "firmware" / "build" / "cortex-m"
LOCK = REPO / "firmware" / "build" / ".cortex-m.lock"


def locked_make(*targets):
    LOCK.parent.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["flock", str(LOCK), "make", "-s", *targets], cwd=REPO, capture_output=True,
                          text=True, timeout=900)


@pytest.fixture(scope="module")
def image():
    run = locked_make("firmware-target")
    assert run.returncode == 0, run.stdout + run.stderr
    return run.stdout


@pytest.fixture(scope="module")
def qemu(image):
    locked_make("qemu-tools")  # installs qemu-system-arm when missing
    exe = shutil.which("qemu-system-arm")
    if exe is None:
        pytest.skip("qemu-system-arm could not be installed (apt-get install qemu-system-arm failed)")
    return exe


def test_fw_cortexm_image_within_budget(image):
    m = re.search(r"flash (\d+) bytes of (\d+) .*RAM (\d+) bytes of (\d+)", image)
    assert m, image
    flash, flash_budget, ram, ram_budget = map(int, m.groups())
    assert flash_budget == 128 * 1024 and ram_budget == 32 * 1024
    assert 0 < flash <= flash_budget and 0 < ram <= ram_budget
    assert (OUT / "kerf-fw.bin").stat().st_size == flash


def test_fw_cortexm_vector_table(image):
    head = (OUT / "kerf-fw.bin").read_bytes()[:16 * 4]
    sp, reset, nmi, hardfault = struct.unpack_from("<4I", head)
    assert sp == 0x20000000 + 32 * 1024  # stack at the top of the 32 KiB budget
    for vector in (reset, nmi, hardfault):
        assert vector & 1 == 1  # Thumb
        assert 0x08000000 <= vector < 0x08000000 + 128 * 1024


class Board:
    """QEMU's netduinoplus2 with serial0 (USART1) on this process's pipes."""

    def __init__(self, exe, serial1="null"):
        self.proc = subprocess.Popen(
            [exe, "-M", "netduinoplus2", "-display", "none", "-monitor", "none", "-serial", "stdio",
             "-serial", serial1, "-kernel", str(OUT / "kerf-fw.elf")],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.buffer = b""

    def read_until(self, pattern, timeout=20.0):
        end = time.monotonic() + timeout
        while not re.search(pattern, self.buffer):
            left = end - time.monotonic()
            assert left > 0, f"no {pattern!r} from the board; got {self.buffer!r}"
            ready, _, _ = select.select([self.proc.stdout], [], [], min(left, 0.2))
            if ready:
                chunk = os.read(self.proc.stdout.fileno(), 4096)
                assert chunk, f"QEMU exited: {self.proc.stderr.read()!r}"
                self.buffer += chunk
        m = re.search(pattern, self.buffer)
        out, self.buffer = self.buffer[:m.end()], self.buffer[m.end():]
        return out

    def send(self, data):
        self.proc.stdin.write(data)
        self.proc.stdin.flush()

    def close(self):
        self.proc.kill()
        self.proc.wait()


@pytest.fixture
def board(qemu):
    b = Board(qemu)
    yield b
    b.close()


def test_fw_cortexm_boots_in_qemu_and_answers(board):
    welcome = board.read_until(rb"Grbl 1\.1\w* \['\$' for help\]\r\n")
    assert b"Grbl 1.1h" in welcome
    board.send(b"$I\n")
    info = board.read_until(rb"ok\r\n")
    assert b"[VER:1.1h" in info
    board.send(b"G21G91G1X1.5F600\n")
    assert board.read_until(rb"(ok|error:\d+)\r\n").endswith(b"ok\r\n")
    board.send(b"G5\n")  # an unsupported command: GRBL's error 20
    assert board.read_until(rb"(ok|error:\d+)\r\n").endswith(b"error:20\r\n")
    # the move runs on the emulated chip (step ticks from SysTick under QEMU)
    for _ in range(100):
        board.send(b"?")
        status = board.read_until(rb"<[^>]*>\r\n")
        if status.startswith(b"<Idle") or b"<Idle" in status:
            break
        time.sleep(0.05)
    assert b"<Idle|MPos:1.500,0.000,0.000" in status


def test_fw_cortexm_modbus_on_usart2(qemu):
    """The chip's Modbus slave: reads, and a mailbox line that moves the machine. QEMU hands
    the guest its bytes only as fast as its main loop turns, so under load a gap between two
    bytes may pass 1.5 characters and the frame is dropped (counted in input register 32):
    the client retries, as a Modbus master does on a real line with noise."""
    from pymodbus.client import ModbusSerialClient

    board = Board(qemu, serial1="pty")
    try:
        # QEMU names serial1's pty on stdout ("char device redirected to …") before the welcome
        head = board.read_until(rb"Grbl 1\.1\w* \['\$' for help\]\r\n")
        pty = re.search(rb"/dev/pts/\d+", head)
        assert pty, f"QEMU did not name serial1's pty: {head!r}"
        client = ModbusSerialClient(port=pty.group(0).decode(), baudrate=19200, parity="N", timeout=1, retries=4)
        assert client.connect()

        def ask(request, function, attempts=8):
            # RTU has no transaction ids: the late answer to a retried request can arrive as the
            # answer to the next one (seen once in a CI run), so an answer to another function is skipped;
            # a request whose every retry was dropped (the suite on 2 busy cores) is asked again
            from pymodbus.exceptions import ModbusIOException

            for _ in range(attempts):
                try:
                    r = request()
                except ModbusIOException:
                    continue
                if r.function_code & 0x7F == function:
                    return r
            raise AssertionError(f"no answer to function {function} in {attempts} requests")

        regs = ask(lambda: client.read_input_registers(0, count=30, device_id=1), 4).registers
        assert regs[0] == 0 and regs[18] == 15 and regs[29] == 101
        refused = ask(lambda: client.write_coil(0, True, device_id=1), 5)
        assert refused.isError() and refused.exception_code == 1
        board.send(b"$40=1\n")
        board.read_until(rb"ok\r\n")
        line = b"G1X1F600"
        words = [(line[i] << 8) | line[i + 1] for i in range(0, len(line), 2)]
        assert not ask(lambda: client.write_registers(100, [1, len(line)] + words, device_id=1), 16).isError()
        for _ in range(100):
            regs = ask(lambda: client.read_input_registers(0, count=30, device_id=1), 4).registers
            if regs[27:29] == [1, 0] and regs[0] == 0 and regs[18] == 15:
                break
            time.sleep(0.05)
        assert regs[27:29] == [1, 0]  # answered ok
        assert regs[4:6] == [0, 1000]  # MPos X = 1.000 mm
        client.close()
    finally:
        board.close()
