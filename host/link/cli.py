"""`kerf send JOB.nc (--port DEV [--baud B] | --sim)`: stream a job to a GRBL 1.1 controller.

Also `--modbus URL` (the controller's Modbus G-code mailbox instead of its text protocol),
`--cell HOST:PORT` (cell interlocks), `--resume` (continue an interrupted job from its journal),
`--check` (a check-mode pass before cutting), `--send-response` (one line at a time),
`--command hold|resume|reset|unlock` (one operator command). In a terminal, keys act while
the job runs: space/! feed hold, ~/c cycle start, x soft reset.
"""
from pathlib import Path

from host.argtypes import nonneg_float, positive_float, positive_int


def register(subparsers):
    p = subparsers.add_parser("send", help="stream a job to a GRBL 1.1-compatible controller, real or simulated",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("job", nargs="?", help="G-code file (JOB.nc); may be left out with --command")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial device of the controller, e.g. /dev/ttyUSB0")
    where.add_argument("--sim", action="store_true", help="start the simulated cell and stream to it")
    where.add_argument("--modbus", metavar="URL",
                       help="stream over the controller's Modbus mailbox: rtu:///dev/ttyX?baud=19200 or tcp://HOST:PORT")
    p.add_argument("--baud", type=positive_int, default=115200, help="serial baud rate (default 115200)")
    p.add_argument("--cell", metavar="HOST:PORT", help="cell I/O (Modbus TCP) whose interlocks must be good")
    p.add_argument("--resume", action="store_true", help="continue an interrupted job from its journal")
    p.add_argument("--journal", help="journal file (default: JOB.nc.journal.sqlite beside the job)")
    p.add_argument("--check", action="store_true", help="run the whole job in GRBL check mode ($C) before cutting")
    p.add_argument("--send-response", action="store_true", help="wait for each line's answer before the next")
    p.add_argument("--auto-resume", type=nonneg_float, metavar="S",
                   help="with --cell: cycle start once the cell has been good for S seconds after an interlock hold")
    p.add_argument("--no-air", action="store_true", help="the job does not need air assist (cell check)")
    p.add_argument("--trace", help="with --sim: write the plant trace (CONTRACTS §6) to this file")
    p.add_argument("--poll-hz", type=float, default=5.0, help="status polling rate (default 5 Hz, at most 10)")
    p.add_argument("--timeout", type=positive_float, default=5.0, help="seconds to wait for the controller to answer (default 5)")
    p.add_argument("--command", choices=["hold", "resume", "reset", "unlock"],
                   help="send one operator command to the controller at --port instead of a job")
    p.add_argument("--quiet", action="store_true", help="no progress bar (and no keys)")
    p.set_defaults(func=run)


def run(args):
    from host.errors import InputError
    from host.link.progress import ProgressBar, estimate_seconds
    from host.link.keys import interactive
    from host.link.send import read_program, send_job

    if args.command:
        if not args.port:
            raise InputError(None, "--command", "needs --port")
        from host.link.send import machine_command

        st = machine_command(args.port, args.baud, args.command, args.timeout)
        print(f"{args.command}: controller {st['state'] if st else 'did not report'}")
        return
    if not args.job:
        raise InputError(None, "JOB", "a G-code file to send is needed (or --command)")
    if not 0 < args.poll_hz <= 10:
        raise InputError(None, "--poll-hz", f"must be in (0, 10], not {args.poll_hz:g}")
    if args.resume and not args.port:
        raise InputError(None, "--resume", "needs --port: a job resumes on the controller it was sent to "
                         "(a simulated cell starts afresh)")
    if args.trace:
        from host.fileio import check_outputs

        check_outputs([args.trace], inputs=[args.job])
    lines = read_program(args.job)
    bar = ProgressBar(len(lines), estimate_seconds(Path(args.job).read_text()), quiet=args.quiet)
    try:
        if args.modbus:
            from host.link.modbus import stream_modbus

            n, secs = stream_modbus(args.modbus, list(enumerate(t for _, t in lines)), progress=bar)
            print(f"sent {n} lines over Modbus in {secs:.1f} s; controller Idle")
            return
        if args.resume:
            from host.link.resume import resume_file

            result, start = resume_file(args.job, args.port, args.baud, journal_path=args.journal, progress=bar,
                                        poll_hz=args.poll_hz, timeout=args.timeout, cell=args.cell,
                                        need_air=not args.no_air, auto_resume_s=args.auto_resume)
            print(f"resumed from line {start + 1}: sent {result.lines_acked} lines in {result.seconds:.1f} s; "
                  f"controller Idle")
            return
        kw = dict(check=args.check, send_response=args.send_response, cell=args.cell, journal_path=args.journal,
                  progress=bar, poll_hz=args.poll_hz, need_air=not args.no_air, timeout=args.timeout,
                  auto_resume_s=args.auto_resume, keys=not args.quiet and interactive())
        if args.sim:
            from hil_sim.cell import SimCell

            with SimCell(trace=args.trace, speed="max") as cell:
                result = send_job(args.job, cell.port, args.baud, **kw)
        else:
            result = send_job(args.job, args.port, args.baud, **kw)
    finally:
        bar.close()
    print(f"sent {result.lines_acked} lines in {result.seconds:.1f} s; controller Idle")
