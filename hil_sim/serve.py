"""Running the cell as a command (`kerf sim --pty` / `--stdio`) until it is stopped."""
import signal
import subprocess
import sys
import threading

from hil_sim.cell import SimCell


def _stop_event():
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def serve_pty(args):
    """Print the endpoints, then run until SIGINT/SIGTERM; a reconnect prints the new port."""
    stop = _stop_event()
    with SimCell(trace=args.trace, speed=args.speed, scenario=args.scenario, seed=args.seed, nvs=args.nvs,
                 baud=args.baud, modbus_rtu=True) as cell:
        print(f"port: {cell.port}", flush=True)
        if cell.modbus_rtu:
            print(f"modbus-rtu: {cell.modbus_rtu}", flush=True)
        print(f"cell-io: {cell.cell_io[0]}:{cell.cell_io[1]}", flush=True)
        shown = cell.port
        while not stop.wait(0.05):
            if cell.relay.connected and cell.relay.port != shown:
                shown = cell.relay.port
                print(f"port: {shown}", flush=True)
    return 0


def serve_stdio(args):
    """The firmware's UART on this process's stdin/stdout (it inherits them, so no byte passes through
    Python); the cell I/O device runs beside it, its endpoint on stderr. Scenarios need --pty."""
    from hil_sim.cellio import CellIOServer, CellSignals
    from hil_sim.firmware import check_nvs_file, find_firmware

    if args.scenario:
        from host.errors import InputError

        raise InputError(args.scenario, None, "a scenario needs --pty (its faults act on the relayed line)")
    binary = find_firmware()
    cmd = [str(binary), "--stdio", "--modbus-pty", "--speed", args.speed, "--baud", str(args.baud)]
    if args.trace:
        cmd += ["--trace", args.trace]
    if args.nvs:
        check_nvs_file(args.nvs)
        cmd += ["--nvs", args.nvs]
    signals = CellSignals()
    server = CellIOServer(signals)
    print(f"cell-io: {server.address[0]}:{server.address[1]}", file=sys.stderr, flush=True)
    try:
        return subprocess.call(cmd)
    finally:
        server.close()
