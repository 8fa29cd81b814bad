"""`kerf sim`: start the simulated cell (CONTRACTS §1), or photograph a cut sheet with --capture."""
from host.argtypes import nonneg_int, positive_int, sim_speed


def register(subparsers):
    p = subparsers.add_parser("sim", help="start the simulated cell",
                              description="Start the simulated cell: the firmware sim port, its serial line, the cell "
                              "I/O Modbus TCP device and a fault scenario. With --capture, photograph the sheet a "
                              "trace cut instead.")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--stdio", action="store_true",
                     help="the controller's UART is this process's stdin/stdout (raw bytes)")
    how.add_argument("--pty", action="store_true",
                     help="create a pseudo-terminal; print 'port: /dev/pts/N', 'modbus-rtu: /dev/pts/M' and "
                     "'cell-io: 127.0.0.1:PORT', then serve until SIGINT/SIGTERM")
    p.add_argument("--trace", help="write the plant trace (CONTRACTS §6) to this file; with --capture, the trace to read")
    p.add_argument("--speed", type=sim_speed, default="max", help="simulated time runs X times real time, or 'max' (default)")
    p.add_argument("--scenario", help="fault scenario (TOML, see hil_sim/scenario.py)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of every random choice (default 0)")
    p.add_argument("--nvs", help="the controller's non-volatile store file (kept across runs)")
    p.add_argument("--baud", type=positive_int, default=115200, help="emulated serial line rate (default 115200)")
    p.add_argument("--capture", metavar="FILE", help="write a camera image (PNG) of the sheet cut by --trace for --job")
    p.add_argument("--job", help="with --capture: the job (kerf.job/1) whose sheet was cut")
    p.add_argument("--camera", help="with --capture: camera profile (kerf.camera/1; default: the shipped one)")
    p.set_defaults(func=run)


def run(args):
    from host.errors import InputError

    if args.capture:
        if args.stdio or args.pty:
            raise InputError(None, "--capture", "photographs a finished trace; do not combine it with --stdio/--pty")
        if not args.job or not args.trace:
            raise InputError(None, "--capture", "needs --job JOB.job.json and --trace TRACE.csv")
        from hil_sim.capture import capture_file

        capture_file(args.capture, args.job, args.trace, camera=args.camera, scenario=args.scenario, seed=args.seed)
        print(f"image: {args.capture}")
        return 0
    if not (args.stdio or args.pty):
        raise InputError(None, "kerf sim", "say how to reach the controller: --stdio or --pty (or --capture FILE)")
    from hil_sim.serve import serve_pty, serve_stdio
    from host.fileio import check_outputs

    # the trace is merged into place when the cell stops: a bad path had been found only then, the session's trace lost
    check_outputs([args.trace], inputs=[args.nvs, args.scenario])
    if args.stdio:
        return serve_stdio(args)
    return serve_pty(args)
