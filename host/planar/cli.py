"""`kerf planar`: intersecting planar pieces (Schwartzburg & Pauly 2013).

    kerf planar DESIGN.json -o OUTDIR
    kerf planar --generate grid|radial MESH -o OUTDIR     (writes OUTDIR/design.json first)

Writes OUTDIR/stencils.json (kerf.pieces/1), assembly.json (kerf.assembly/1), assembled.png,
stencils.png and stencils.svg, all at once (nothing is left half-written).  Exit 2: bad design
(planes missing the volume, degenerate normals, a locked cycle of fixed pieces); exit 1: the method
ran but found no feasible assembly.
"""
from host.argtypes import nonneg_float, nonneg_int, positive_float


def register(subparsers):
    p = subparsers.add_parser("planar", help="intersecting planar pieces (Schwartzburg & Pauly)",
                              description="Interlocking planar pieces from a kerf.planar-design/1 file or a mesh.")
    p.add_argument("design", metavar="DESIGN.json|MESH", help="the design (or, with --generate, a mesh STL/OBJ)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output directory")
    p.add_argument("--generate", choices=["grid", "radial"], help="make the planes from the mesh alone")
    p.add_argument("--counts", default="4,4,0", help="grid: slices normal to x,y,z (default 4,4,0)")
    p.add_argument("--spokes", type=int, default=6, help="radial: half-plane spokes around the z axis")
    p.add_argument("--rings", type=int, default=2, help="radial: slices normal to the z axis")
    p.add_argument("--hub", type=nonneg_float, default=None, help="radial: spokes start this far from the axis (mm)")
    p.add_argument("--thickness", type=positive_float, default=3.0, help="generated designs: material thickness σ (mm)")
    p.add_argument("--max-cut-angle", type=nonneg_float, default=0.0, help="generated designs: t_α in degrees")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the k-means clustering")
    p.add_argument("--dogbone", type=nonneg_float, default=0.0, metavar="MM",
                   help="router tool diameter: add dogbone corners to the slits (0: laser, none)")
    p.add_argument("--verbose", action="store_true")
    p.set_defaults(func=run)


def run(args):
    import sys
    from pathlib import Path

    from host import draw
    from host.errors import InputError
    from host.fileio import atomic_dir, json_text
    from host.pieces import pieces_doc
    from host.planar.design import read_design
    from host.planar.generate import generated_design
    from host.planar.pipeline import solve, stencils_and_assembly
    from host.planar.render import assembled_panel, stencil_panel

    if args.dogbone < 0:
        raise InputError(None, "--dogbone", "tool diameter must be >= 0")
    log = (lambda m: print(m, file=sys.stderr)) if args.verbose else None
    out = Path(args.output)
    with atomic_dir(out) as tmp:
        if args.generate:
            design_path = generated_design(args, tmp, out)
        else:
            design_path = Path(args.design)
        design = read_design(design_path)
        if args.generate:
            design["path"] = out / "design.json"
            design_path.unlink()
        result = solve(design, seed=args.seed, dogbone_r=args.dogbone / 2, log=log)
        entries, asm, outlines3d = stencils_and_assembly(result, design)
        (tmp / "stencils.json").write_text(json_text(pieces_doc(entries)))
        (tmp / "assembly.json").write_text(json_text(asm))
        (tmp / "assembled.png").write_bytes(draw.png([assembled_panel(outlines3d)], titles=["assembled"]))
        panel = stencil_panel(entries)
        (tmp / "stencils.png").write_bytes(draw.png([panel], titles=["stencils"]))
        (tmp / "stencils.svg").write_text(draw.svg([panel], titles=["stencils"]))
    first = result["first_opt"]
    print(f"{len(entries)} pieces, {len(asm['slits'])} slits, {len(asm['steps'])} steps, {result['rigidity']}; "
          f"orientation {first['seconds']:.2f} s, largest normal change {first['max_normal_change_deg']:.2f} deg "
          f"-> {out}")
