"""The `kerf dissect lattice` pipeline: figures → search → documents, written atomically."""
from pathlib import Path

from host.errors import JobFailed, warn
from host.fileio import atomic_dir, atomic_write, check_outputs, json_text, write_files
from host.dissect.lattice import output
from host.dissect.lattice.figures import load_figures
from host.dissect.lattice.search import Params, make_problem, solve, split_labels


def params_from_args(args):
    return Params(max_pieces=args.max_pieces, seed=args.seed, workers=args.workers or 0,
                  time_limit=args.time_limit, area_weight=args.area_weight, iterations=args.iterations,
                  restarts=args.restarts, keep=args.keep)


def dissect(args):
    lattice, figures = load_figures(args.figures, args.lattice, args.max_cells)
    out = Path(args.output)
    pictures = [] if args.no_pictures else [out.with_suffix(".svg"), out.with_suffix(".png")]
    check_outputs([out, args.pieces_out, args.stl_dir and Path(args.stl_dir) / "p0.stl", *pictures],
                  inputs=args.figures)
    prob = make_problem(lattice, figures)
    params = params_from_args(args)
    best, stats = solve(prob, params)
    labels = split_labels(prob, best.labels)
    if not best.exact:
        labels = output.connected_pieces(figures, labels)
    stats.update({"exact": bool(best.exact), "mismatch": int(best.matching), "split_pieces": int(best.split),
                  "area_variance": round(best.area_var, 4)})
    if lattice == "cubic":
        stats["interlocked"] = bool(best.interlocked)
    write_outputs(args, out, lattice, figures, labels, stats)
    if not best.exact:
        why = "time limit" if stats["seconds"] >= params.time_limit else f"--max-pieces {params.max_pieces}"
        raise JobFailed(f"{out}: no exact dissection within {why}; wrote the best found "
                        f"({output.dissection_doc(lattice, figures, labels, stats)['pieces']} pieces, "
                        f"mismatch {best.matching}, {best.split} split pieces)")
    if lattice == "cubic" and best.interlocked:
        warn(out, None, "the only exact dissections found are interlocked (no piece slides out along an axis at "
             "some step)")
    fewest = " (the fewest possible: see stats.lower_bound)" if stats["pieces"] == stats.get("lower_bound") else ""
    print(f"{out}: {stats['pieces']} pieces{fewest}, {stats['seconds']} s")
    return 0


def write_outputs(args, out, lattice, figures, labels, stats):
    doc = output.dissection_doc(lattice, figures, labels, stats)
    stats["pieces"] = doc["pieces"]
    files = {}
    if not args.no_pictures:
        svg, png = output.pictures(figures, labels)
        files[out.with_suffix(".svg")] = svg
        files[out.with_suffix(".png")] = png
    if args.pieces_out:
        files[Path(args.pieces_out)] = json_text(output.cut_pieces(figures, labels, args.cell_size))
    meshes = None
    if lattice == "cubic" and (args.stl_dir or args.cell_size):
        meshes = output.piece_meshes(figures[0], labels[0], args.cell_size or 1.0)
    # everything is computed before anything is written, so a failure leaves nothing half-done
    write_files(files)
    if meshes is not None:
        stl_dir = Path(args.stl_dir) if args.stl_dir else out.with_name(out.stem + "-stl")
        with atomic_dir(stl_dir) as tmp:
            for pid, mesh in meshes.items():
                (tmp / f"p{pid}.stl").write_bytes(mesh.export(file_type="stl"))
    atomic_write(out, output.dumps(doc))
