"""`kerf dissect lattice`: exact lattice dissection (Zhou & Wang 2012).

Only argparse-level code at import time; the solver is imported inside `run`."""

from host.argtypes import cell_size_mm, nonneg_float, nonneg_int, positive_int
from host.errors import InputError

DEFAULT_MAX_CELLS = 20000


def register(subparsers):
    p = subparsers.add_parser(
        "lattice", help="exact lattice dissection (Zhou & Wang)",
        description="Find a small set of pieces that forms every given lattice figure exactly "
                    "(hierarchical clustering of Zhou & Wang 2012). Writes OUT.json "
                    "(kerf.lattice-dissection/1) and OUT.svg / OUT.png pictures.")
    p.add_argument("figures", nargs="+", metavar="FIG", help="figure files (CONTRACTS §2), two or more")
    p.add_argument("-o", "--output", required=True, metavar="OUT.json", help="labels document to write")
    p.add_argument("--lattice", choices=("square", "triangle", "cubic"), help="lattice (default: from the files)")
    p.add_argument("--max-pieces", type=positive_int, default=16, metavar="N",
                   help="give up (exit 1) when N pieces are not enough (default 16)")
    p.add_argument("--seed", type=nonneg_int, default=1, help="random seed (default 1)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes for the random exploration (default: all cores)")
    p.add_argument("--time-limit", type=nonneg_float, default=600.0, metavar="S",
                   help="give up (exit 1) after S seconds (default 600)")
    p.add_argument("--area-weight", type=nonneg_float, default=1.0, metavar="W",
                   help="weight of the area-balance term, multiplies λ = ½·0.8^(ℓ-1) (default 1; 0 disables)")
    p.add_argument("--restarts", type=positive_int, default=400, metavar="N", help="random tries per level (N, default 400)")
    p.add_argument("--iterations", type=positive_int, default=100, metavar="R",
                   help="back-and-forth refinement iterations per try (R, default 100)")
    p.add_argument("--keep", type=positive_int, default=0, metavar="NB",
                   help="candidates kept per level (N_b, default 30; 60 on the cubic lattice)")
    p.add_argument("--max-cells", type=positive_int, default=DEFAULT_MAX_CELLS, metavar="N",
                   help=f"largest figure accepted, in lattice elements (default {DEFAULT_MAX_CELLS})")
    p.add_argument("--pieces-out", metavar="FILE", help="also write the pieces as kerf.pieces/1 (needs --cell-size)")
    p.add_argument("--cell-size", type=cell_size_mm, metavar="MM",
                   help="cell side in mm for --pieces-out and STL (3D: the layer thickness)")
    p.add_argument("--stl-dir", metavar="DIR", help="3D: directory for one STL per piece (default OUT-stl/ with --cell-size)")
    p.add_argument("--no-pictures", action="store_true", help="do not write OUT.svg / OUT.png")
    p.set_defaults(func=run)


def check_args(args):
    if len(args.figures) < 2:
        raise InputError(None, "FIG", "need at least two figures to dissect")
    if args.pieces_out and args.cell_size is None:
        raise InputError(None, "--pieces-out", "needs --cell-size MM")


def run(args):
    check_args(args)
    from host.dissect.lattice.app import dissect

    return dissect(args)
