"""`kerf run RECIPE.toml -o OUTDIR`: the whole chain — dissect, nest, G-code, send, photograph, verify, report.

A recipe names where the pieces come from (a pieces file, or a dissection to run), the
machine profile and material, the cell (simulated unless a port is given) and the camera.
Relative paths in a recipe are relative to the recipe file. The outputs of CONTRACTS §8
are written into OUTDIR; a recipe with bad input writes nothing.
"""
import argparse
import contextlib
import io
import re
import tomllib
from pathlib import Path

from gcode.profile import DEFAULT_PROFILE
from host.argtypes import cell_size_mm, nonneg_float, nonneg_int, positive_float, positive_int, sim_speed
from host.errors import InputError, JobFailed, MachineFault
from host.fileio import atomic_dir, json_text


def register(subparsers):
    p = subparsers.add_parser("run", help="the whole chain: dissect, nest, G-code, send, photograph, verify, report")
    p.add_argument("recipe", help="recipe file (TOML)")
    p.add_argument("-o", "--out", help="output folder (default: out/<recipe name>)")
    p.add_argument("--seed", type=nonneg_int, help="override the recipe's seed")
    p.set_defaults(func=run)


RECIPE_KEYS = {
    "recipe": {"name", "seed"},
    "pieces": {"file"},
    "dissect": {"method", "figures", "shapes", "design", "pieces", "cell_size_mm", "seed", "workers", "time_limit_s",
                "max_pieces"},
    "cut": {"profile", "material", "compensate", "sheet"},
    "cell": {"simulated", "port", "baud", "speed", "scenario"},
    "camera": {"profile", "image", "capture"},
}

# what each value must be that no command reads from a command line of its own (the [dissect] numbers are read
# as their flags would be: _checked); TOML already gives strings, booleans and tables their type
RECIPE_KINDS = {
    ("recipe", "name"): "name", ("recipe", "seed"): nonneg_int, ("pieces", "file"): "string",
    ("dissect", "method"): "string", ("dissect", "figures"): "strings", ("dissect", "shapes"): "strings",
    ("dissect", "design"): "string", ("dissect", "seed"): nonneg_int,
    ("cut", "profile"): "string", ("cut", "material"): "string", ("cut", "compensate"): "boolean",
    ("cut", "sheet"): "table",
    ("cell", "simulated"): "boolean", ("cell", "port"): "string", ("cell", "baud"): positive_int,
    ("cell", "speed"): sim_speed, ("cell", "scenario"): "string",
    ("camera", "profile"): "string", ("camera", "image"): "string", ("camera", "capture"): "string",
}
_KIND_TEST = {"string": lambda v: isinstance(v, str) and v != "",
              # the default OUTDIR is out/<name>: "../../x" had written outside it
              "name": lambda v: isinstance(v, str) and v not in ("", ".", "..") and not re.search(r"[/\\\0]", v),
              "strings": lambda v: isinstance(v, list) and all(isinstance(x, str) and x != "" for x in v),
              "boolean": lambda v: isinstance(v, bool), "table": lambda v: isinstance(v, dict)}
_KIND_NAME = {"string": "a non-empty string", "name": "a file name without folders", "strings": "a list of file names", "boolean": "true or false",
              "table": "a table"}


def _check_kinds(doc, path):
    for (table, key), kind in RECIPE_KINDS.items():
        if key not in doc.get(table, {}):
            continue
        value, place = doc[table][key], f"[{table}] {key}"
        if kind in _KIND_TEST:
            if not _KIND_TEST[kind](value):
                raise InputError(path, place, f"expected {_KIND_NAME[kind]}, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise InputError(path, place, f"expected a number, got {value!r}")
        else:
            try:
                kind(str(value))
            except argparse.ArgumentTypeError as e:
                raise InputError(path, place, str(e)) from None


# where make_job's own errors come from when the recipe gave the value: its flags', and the profile's [sheet]
_CUT_PLACES = {"--profile": "profile", "--material": "material", "sheet": "sheet"}


def _check_cut(cut, path):
    """The [cut] table resolved as make_job will resolve it (profile, material, sheet on the bed), before anything
    is written; an error in a value the recipe gave names the recipe and its key, not the profile."""
    from gcode.api import check_sheet_on_bed, sheet_override
    from gcode.profile import resolve_profile

    sheet = cut.get("sheet") or {}
    try:
        check_sheet_on_bed(resolve_profile(cut["profile"], material=cut.get("material"),
                                           overrides=sheet_override(sheet or None)))
    except InputError as e:
        key = _CUT_PLACES.get(e.place) if e.file is None else None
        m = re.fullmatch(r"\[sheet\](?: (\w+))?", e.place or "")
        if key is None and sheet and m and (m.group(1) is None or m.group(1) in sheet):
            key = f"sheet.{m.group(1)}" if m.group(1) else "sheet"
        if key is None:
            raise
        raise InputError(path, f"[cut] {key}", e.problem) from None


def read_recipe(path):
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except OSError as e:
        raise InputError(path, None, f"cannot read: {e}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(path, None, f"malformed TOML: {e}") from None
    for table, value in doc.items():
        if table not in RECIPE_KEYS:
            raise InputError(path, f"[{table}]", f"unknown table (expected one of {', '.join(RECIPE_KEYS)})")
        if not isinstance(value, dict):
            raise InputError(path, table, "expected a table")
        for key in value:
            if key not in RECIPE_KEYS[table]:
                raise InputError(path, f"[{table}] {key}", f"unknown key (expected one of {', '.join(sorted(RECIPE_KEYS[table]))})")
    _check_kinds(doc, path)
    if ("pieces" in doc) == ("dissect" in doc):
        raise InputError(path, None, "a recipe needs exactly one of [pieces] file = … or [dissect]")
    if "pieces" in doc and "file" not in doc["pieces"]:
        raise InputError(path, "[pieces]", "missing key 'file'")
    base = path.parent

    def resolve(p):
        return str((base / p).resolve()) if p is not None else None

    if "dissect" in doc:
        d = doc["dissect"]
        for key in ("figures", "shapes"):
            if key in d:
                d[key] = [resolve(f) for f in d[key]]
                for f in d[key]:
                    if not Path(f).is_file():
                        raise InputError(path, f"[dissect] {key}", f"no such file {f}")
        if "design" in d:
            d["design"] = resolve(d["design"])
    if "pieces" in doc:
        doc["pieces"]["file"] = resolve(doc["pieces"]["file"])
        if not Path(doc["pieces"]["file"]).is_file():
            raise InputError(path, "[pieces] file", f"no such file {doc['pieces']['file']}")
    cut = doc.setdefault("cut", {})
    cut.setdefault("profile", DEFAULT_PROFILE)
    if cut["profile"].endswith(".toml"):
        cut["profile"] = resolve(cut["profile"])
    if str(cut.get("material", "")).endswith(".toml"):
        cut["material"] = resolve(cut["material"])
    _check_cut(cut, path)
    cell = doc.setdefault("cell", {})
    cell.setdefault("simulated", "port" not in cell)
    if cell.get("scenario"):
        cell["scenario"] = resolve(cell["scenario"])
    cam = doc.setdefault("camera", {})
    for key in ("profile", "image"):
        if cam.get(key):
            cam[key] = resolve(cam[key])
    if cam.get("profile"):
        from host.verify.profile import read_camera

        read_camera(cam["profile"])  # now, not after the cut
    if not cell["simulated"]:
        if not (cam.get("image") or cam.get("capture")):
            raise InputError(path, "[camera]", "a real cell needs capture = \"command writing {path}\" or image = …")
        if not cam.get("profile"):
            raise InputError(path, "[camera] profile", "a real cell needs its calibrated camera profile")
    doc.setdefault("recipe", {}).setdefault("name", path.stem)
    doc["recipe"].setdefault("seed", 1)
    doc["_path"] = str(path)
    return doc


def _checked(d, key, kind, recipe_path):
    """d[key] as the command line's type `kind` would read it, else an InputError naming the recipe and the key
    (not the usage text of the command the recipe runs)."""
    try:
        return kind(str(d[key]))
    except argparse.ArgumentTypeError as e:
        raise InputError(recipe_path, f"[dissect] {key}", str(e)) from None


def dissect_argv(d, recipe_path, out, seed):
    """The `kerf` command line of the recipe's [dissect] table (paths already resolved)."""
    method = d.get("method")
    common = ["--seed", str(d.get("seed", seed))]
    if "workers" in d:
        common += ["--workers", str(_checked(d, "workers", positive_int, recipe_path))]
    if "time_limit_s" in d:
        limit = _checked(d, "time_limit_s", positive_float if method == "approx" else nonneg_float, recipe_path)
        common += ["--time-limit", str(limit)]
    if method == "lattice":
        if not d.get("figures") or "cell_size_mm" not in d:
            raise InputError(recipe_path, "[dissect]", "method lattice needs figures = [...] and cell_size_mm")
        if len(d["figures"]) < 2:
            raise InputError(recipe_path, "[dissect] figures", f"at least two figures are needed, got {len(d['figures'])}")
        argv = ["dissect", "lattice", *d["figures"], "-o", str(out / "dissection.json"),
                "--pieces-out", str(out / "pieces.json"),
                "--cell-size", str(_checked(d, "cell_size_mm", cell_size_mm, recipe_path)), *common]
        if "max_pieces" in d:
            argv += ["--max-pieces", str(_checked(d, "max_pieces", positive_int, recipe_path))]
        return argv, out / "pieces.json"
    if method == "approx":
        if not d.get("shapes") or "pieces" not in d:
            raise InputError(recipe_path, "[dissect]", "method approx needs shapes = [...] and pieces = K")
        if len(d["shapes"]) < 2:
            raise InputError(recipe_path, "[dissect] shapes", f"at least two shapes are needed, got {len(d['shapes'])}")
        pieces = _checked(d, "pieces", positive_int, recipe_path)
        if pieces < 2:
            raise InputError(recipe_path, "[dissect] pieces", f"K must be at least 2, got {pieces}")
        return (["dissect", "approx", *d["shapes"], "--pieces", str(pieces), "-o", str(out / "dissection.json"),
                 "--pieces-out", str(out / "pieces.json"), *common], out / "pieces.json")
    if method == "planar":
        if not d.get("design"):
            raise InputError(recipe_path, "[dissect]", "method planar needs design = \"DESIGN.json\"")
        return ["planar", d["design"], "-o", str(out / "planar")], out / "planar" / "stencils.json"
    raise InputError(recipe_path, "[dissect] method", f"unknown method {method!r} (lattice, approx or planar)")


def obtain_pieces(recipe, out, outdir, seed):
    """The kerf.pieces/1 file the job cuts: given by the recipe, or computed by a dissection into `out` (the
    temporary folder that becomes `outdir`: what the dissection says names `outdir`, where its files will be)."""
    if "pieces" in recipe:
        return recipe["pieces"]["file"]
    from host.cli import build_parser

    argv, pieces = dissect_argv(recipe["dissect"], recipe["_path"], out, seed)
    args = build_parser().parse_args(argv)
    said = io.StringIO()
    final = lambda text: None if text is None else str(text).replace(str(out), str(outdir))  # noqa: E731
    try:
        with contextlib.redirect_stdout(said):
            status = args.func(args)
    except InputError as e:
        raise InputError(final(e.file), e.place, final(e.problem)) from None
    except (JobFailed, MachineFault) as e:
        raise type(e)(final(e)) from None
    finally:
        print(final(said.getvalue()), end="")
    if status:
        raise JobFailed(f"{recipe['_path']}: the dissection did not succeed (exit {status})")
    return str(pieces)


def cut_on_simulated_cell(recipe, job_nc, out, seed):
    from hil_sim.cell import SimCell
    from host.link.send import send_job

    cell = recipe["cell"]
    with SimCell(trace=out / "trace.csv", speed=cell.get("speed", "max"), scenario=cell.get("scenario"),
                 seed=seed) as sim:
        send_job(job_nc, sim.port, cell.get("baud", 115200))


def photograph_simulated(recipe, job, out, seed):
    """Cut the trace into the simulated sheet and photograph the bed (with the scenario's settling and
    camera faults); returns (image, camera profile). The simulator's truth is not passed on."""
    import cv2

    from hil_sim import camera
    from hil_sim.capture import photograph_job

    cam_doc = camera.default_profile()
    if recipe["camera"].get("profile"):
        from host.verify.profile import read_camera
        cam_doc = read_camera(recipe["camera"]["profile"])
    image, _truth = photograph_job(job, out / "trace.csv", cam_doc, recipe["cell"].get("scenario"), seed)
    ok, buf = cv2.imencode(".png", image)
    (out / "camera.png").write_bytes(buf.tobytes())
    (out / "camera.json").write_text(json_text(cam_doc))
    return image, cam_doc


def cut_on_real_cell(recipe, job_nc, out):
    """Stream to the machine at [cell] port, then take (or read) the photograph; returns (image, camera profile)."""
    import shlex
    import subprocess

    import cv2

    from host.link.send import send_job
    from host.verify.profile import read_camera

    cell, cam = recipe["cell"], recipe["camera"]
    send_job(job_nc, cell["port"], cell.get("baud", 115200))
    photo = out / "camera.png"
    if cam.get("capture"):
        cmd = cam["capture"].replace("{path}", shlex.quote(str(photo)))
        done = subprocess.run(cmd, shell=True, capture_output=True, text=True)
        if done.returncode != 0 or not photo.is_file():
            raise MachineFault(f"camera capture command failed ({done.returncode}): {done.stderr.strip()[-200:]}")
    else:
        photo.write_bytes(Path(cam["image"]).read_bytes())
    image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise InputError(photo, None, "cannot read the photograph")
    cam_doc = read_camera(cam["profile"])
    (out / "camera.json").write_text(json_text(cam_doc))
    return image, cam_doc


def run(args):
    recipe = read_recipe(args.recipe)
    seed = args.seed if args.seed is not None else int(recipe["recipe"]["seed"])
    outdir = Path(args.out or Path("out") / recipe["recipe"]["name"])
    with atomic_dir(outdir) as out:
        # a job that ran and failed (the dissection fell short, verification, alarm) keeps what it wrote
        report, failure = chain(recipe, out, outdir, seed)
    if failure:
        raise failure
    print_summary(report, outdir)
    if not report["pass"]:
        raise JobFailed(f"verification failed: see {outdir / 'report.html'}")


def chain(recipe, out, outdir, seed):
    """Every room of the recipe's job into `out`: (report, None), or (None, the failure) once a room fails."""
    try:
        pieces = obtain_pieces(recipe, out, outdir, seed)
    except JobFailed as e:
        return None, e
    from gcode.api import make_job

    cut = recipe["cut"]
    job = make_job(pieces, cut["profile"], out / "job.nc", material=cut.get("material"),
                   compensate=cut.get("compensate", True), sheet=cut.get("sheet"))
    try:
        if recipe["cell"]["simulated"]:
            cut_on_simulated_cell(recipe, out / "job.nc", out, seed)
            image, cam_doc = photograph_simulated(recipe, job, out, seed)
        else:
            image, cam_doc = cut_on_real_cell(recipe, out / "job.nc", out)
        from host.verify import write_outputs

        return write_outputs(out / "REPORT.json", image, job, cam_doc, html_path=out / "report.html",
                             png_path=out / "annotated.png", image_name="camera.png", job_name="job.job.json",
                             camera_name="camera.json"), None
    except (JobFailed, MachineFault) as e:
        return None, e  # the trace and the job stay for the post-mortem


def print_summary(report, outdir):
    print(f"report: {outdir / 'REPORT.json'} ({outdir / 'report.html'})")
    for p in report["pieces"]:
        h = p.get("hausdorff_mm")
        m = p.get("mean_deviation_mm")
        dev = "" if h is None else f"  hausdorff {h:.3f} mm  mean deviation {m:.3f} mm  area error {p.get('area_error_mm2', 0):.2f} mm²"
        print(f"  {p['piece']}: {p['status']}{dev}")
    print("every piece passed" if report["pass"] else "NOT every piece passed")
