"""Machine profiles and the material library (TOML), resolved into one plain dict.

A profile names the machine (bed, dialect, units, tool, feeds, acceleration), a
default sheet and material, CAM options and the verifier's tolerances.  A material
file gives per-tool-kind settings (laser: power, speed, passes, kerf, air assist,
engrave settings; router: rpm, feeds, step-down).  `resolve_profile` merges the two
into the *resolved profile* that the job sidecar carries as `job["profile"]`:

- `tool.kerf_mm` is THE cut width used for compensation (laser: the material's kerf;
  router: the tool diameter).  Readers of a job take the kerf from there only.
- `material` holds the cutting settings actually used (`power_s` already in the
  controller's S units, `feed_mm_min`, `passes`, `air_assist`, `step_down_mm`, ...).
- `verify` holds the camera verifier's tolerances.
"""
import copy
import math
import tomllib
from pathlib import Path

from host.errors import InputError

HERE = Path(__file__).resolve().parent
PROFILE_DIR = HERE / "profiles"
MATERIAL_DIR = HERE / "materials"
DIALECTS = ("grbl", "marlin", "linuxcnc")
TOOL_KINDS = ("laser", "router")

VERIFY_DEFAULTS = {"max_hausdorff_mm": 0.25, "max_mean_deviation_mm": 0.06, "max_area_error_rel": 0.01}
CAM_DEFAULTS = {"spacing_mm": 4.0, "edge_margin_mm": 3.0, "rotation_step_deg": 90.0, "direction": "climb",
                "lead_in_mm": 1.0, "lead_out_mm": 1.0, "bridges": 0, "bridge_mm": 0.6, "tabs": 0, "tab_mm": 4.0,
                "tab_height_mm": 1.5, "safe_z_mm": 5.0, "arc_tolerance_mm": 0.025, "flatten_tolerance_mm": 0.02,
                "frame_power_pct": 0.0, "nest_rounds": 10, "nest_time_s": 120.0}

# (table, key): (low, high) inclusive ranges a value must lie in; None = unbounded on that side.
RANGES = {
    ("machine", "rapid_mm_min"): (1.0, 100000.0),
    ("machine", "max_feed_mm_min"): (1.0, 100000.0),
    ("machine", "accel_mm_s2"): (1.0, 100000.0),
    ("tool", "max_s"): (1.0, 100000.0),
    ("tool", "tool_diameter_mm"): (0.01, 50.0),
    ("tool", "rpm_min"): (0.0, 100000.0),
    ("tool", "rpm_max"): (1.0, 100000.0),
    ("tool", "spindle_wait_s"): (0.0, 60.0),
    ("tool", "kerf_mm"): (0.0, 50.0),
    ("sheet", "width"): (1.0, 10000.0),
    ("sheet", "height"): (1.0, 10000.0),
    ("sheet", "thickness"): (0.01, 200.0),
    ("material", "power_pct"): (0.0, 100.0),
    ("material", "engrave_power_pct"): (0.0, 100.0),
    ("material", "feed_mm_min"): (1.0, 100000.0),
    ("material", "engrave_feed_mm_min"): (1.0, 100000.0),
    ("material", "plunge_mm_min"): (1.0, 100000.0),
    ("material", "passes"): (1, 100),
    ("material", "kerf_mm"): (0.0, 5.0),
    ("material", "step_down_mm"): (0.01, 100.0),
    ("material", "rpm"): (0.0, 100000.0),
    ("cam", "spacing_mm"): (0.0, 1000.0),
    ("cam", "edge_margin_mm"): (0.0, 1000.0),
    ("cam", "rotation_step_deg"): (1.0, 360.0),
    ("cam", "lead_in_mm"): (0.0, 100.0),
    ("cam", "lead_out_mm"): (0.0, 100.0),
    ("cam", "bridges"): (0, 100),
    ("cam", "bridge_mm"): (0.0, 100.0),
    ("cam", "tabs"): (0, 100),
    ("cam", "tab_mm"): (0.0, 100.0),
    ("cam", "tab_height_mm"): (0.0, 100.0),
    ("cam", "safe_z_mm"): (0.0, 500.0),
    ("cam", "arc_tolerance_mm"): (0.0, 10.0),
    ("cam", "flatten_tolerance_mm"): (0.0001, 10.0),
    ("cam", "frame_power_pct"): (0.0, 100.0),
    ("cam", "nest_rounds"): (0, 100000),
    ("cam", "nest_time_s"): (0.0, 86400.0),
    ("verify", "max_hausdorff_mm"): (0.0, 100.0),
    ("verify", "max_mean_deviation_mm"): (0.0, 100.0),
    ("verify", "max_area_error_rel"): (0.0, 1.0),
}


def read_toml(path):
    path = Path(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, "is a directory, expected a TOML file") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(path, None, f"malformed TOML: {e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, None, f"cannot read: {e}") from None


def shipped_profiles():
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


def shipped_materials():
    return sorted(p.stem for p in MATERIAL_DIR.glob("*.toml"))


DEFAULT_PROFILE = "grbl-laser"  # the profile of `kerf gcode`, `kerf gcode --check` and recipes that name none


def profile_path(name_or_path):
    """A shipped profile name ('grbl-laser') or a path to a TOML file -> Path."""
    s = str(name_or_path)
    if s.endswith(".toml") or "/" in s:
        return Path(s)
    p = PROFILE_DIR / f"{s}.toml"
    if not p.exists():
        raise InputError(None, "--profile", f"unknown profile {s!r} (shipped: {', '.join(shipped_profiles())}; "
                         "or give a path to a .toml file)")
    return p


def material_path(name_or_path, where):
    s = str(name_or_path)
    if s.endswith(".toml") or "/" in s:
        return Path(s)
    p = MATERIAL_DIR / f"{s}.toml"
    if not p.exists():
        raise InputError(where[0], where[1], f"unknown material {s!r} (library: {', '.join(shipped_materials())})")
    return p


# true or false, not a string that reads as either ("no" had turned laser mode on)
BOOLEANS = {("tool", "laser_mode"), ("material", "air_assist"), ("material", "coolant")}


def _check_number(path, table, key, value, shown=None):
    place = f"[{shown or table}] {key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(path, place, f"expected a number, got {value!r}")
    lo, hi = RANGES[(table, key)]
    if isinstance(lo, int) and isinstance(hi, int) and value != int(value):  # counts: 2.5 passes had cut 2
        raise InputError(path, place, f"expected a whole number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise InputError(path, place, f"value {value} out of range [{lo}, {hi}]")


def _check_ranges(doc, path, shown=None):
    """Every known value of doc's tables in range and of its kind; `shown` maps a table to the name the
    file gives it (a material file's "material" table is its [laser] or [router])."""
    shown = shown or {}
    for (table, key) in RANGES:
        if key in doc.get(table, {}):
            _check_number(path, table, key, doc[table][key], shown.get(table))
    for table, key in BOOLEANS:
        value = doc.get(table, {}).get(key)
        if value is not None and not isinstance(value, bool):
            raise InputError(path, f"[{shown.get(table, table)}] {key}", f"expected true or false, got {value!r}")


def _pair(path, place, value, lo=0.0, hi=100000.0):
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(path, place, f"expected two numbers [x, y], got {value!r}") from None
    if not all(math.isfinite(v) and lo <= v <= hi for v in (a, b)):
        raise InputError(path, place, f"values {value!r} out of range [{lo}, {hi}]")
    return [a, b]


def _material_settings(mat_doc, kind, mat_file):
    """The material's table for the tool kind, flattened with its name and thickness."""
    if kind not in mat_doc or not isinstance(mat_doc[kind], dict):
        raise InputError(mat_file, f"[{kind}]", f"material has no settings for a {kind}")
    out = {"name": mat_doc.get("name", Path(mat_file).stem), "thickness_mm": mat_doc.get("thickness_mm")}
    out.update(mat_doc[kind])
    return out


def resolve_profile(name_or_path, material=None, overrides=None):
    """Load a profile (shipped name or TOML path), merge its material, validate every value.

    `material`: a library name or TOML path overriding the profile's sheet material.
    `overrides`: {table: {key: value}} applied last (e.g. from CLI flags), validated too.
    Returns the resolved profile dict (see module docstring)."""
    path = profile_path(name_or_path)
    doc = copy.deepcopy(read_toml(path))
    for table, values in (overrides or {}).items():
        doc.setdefault(table, {}).update(values)
    for table in ("machine", "tool"):
        if not isinstance(doc.get(table), dict):
            raise InputError(path, f"[{table}]", "missing table")
    dialect = doc.get("dialect")
    if dialect not in DIALECTS:
        raise InputError(path, "dialect", f"unknown dialect {dialect!r} (expected one of {', '.join(DIALECTS)})")
    units = doc.get("units", "mm")
    if units not in ("mm", "in"):
        raise InputError(path, "units", f"unknown units {units!r} (expected 'mm' or 'in')")
    kind = doc["tool"].get("kind")
    if kind not in TOOL_KINDS:
        raise InputError(path, "[tool] kind", f"unknown tool kind {kind!r} (expected laser or router)")
    if "bed_mm" not in doc["machine"]:
        raise InputError(path, "[machine] bed_mm", "missing bed size")
    doc["machine"]["bed_mm"] = _pair(path, "[machine] bed_mm", doc["machine"]["bed_mm"], 1.0, 10000.0)
    doc["machine"].setdefault("origin", "front-left")
    if doc["machine"]["origin"] != "front-left":
        raise InputError(path, "[machine] origin", f"unsupported origin {doc['machine']['origin']!r} "
                         "(kerf writes coordinates with (0,0) at the front-left)")
    for key, default in (("rapid_mm_min", 3000.0), ("max_feed_mm_min", 6000.0), ("accel_mm_s2", 500.0)):
        doc["machine"].setdefault(key, default)
    sheet = doc.setdefault("sheet", {})
    for key, default in (("width", 300.0), ("height", 200.0), ("thickness", 3.0)):
        sheet.setdefault(key, default)
    sheet["origin"] = _pair(path, "[sheet] origin", sheet.get("origin", [0.0, 0.0]), -10000.0, 10000.0)
    doc["cam"] = {**CAM_DEFAULTS, **doc.get("cam", {})}
    if doc["cam"]["direction"] not in ("climb", "conventional"):
        raise InputError(path, "[cam] direction", f"expected 'climb' or 'conventional', got {doc['cam']['direction']!r}")
    doc["verify"] = {**VERIFY_DEFAULTS, **doc.get("verify", {})}

    mat_name = material or sheet.get("material")
    if mat_name is None:
        raise InputError(path, "[sheet] material", "no material given (profile or --material)")
    mat_file = material_path(mat_name, (path, "[sheet] material") if material is None else (None, "--material"))
    mat = _material_settings(read_toml(mat_file), kind, mat_file)
    # each value checked where it is written: the material file's before the profile's [material] overrides it
    _check_ranges({"material": mat}, mat_file, shown={"material": kind})
    own = doc.get("material") if isinstance(doc.get("material"), dict) else {}
    mat.update(own)
    doc["material"] = mat
    sheet["material"] = mat["name"]
    _check_ranges(doc, path)

    def written(key):
        """(file, place) of a material setting: the profile's [material] where it sets it, else the material file."""
        return (path, f"[material] {key}") if key in own else (mat_file, f"[{kind}] {key}")

    _finish_tool(doc, path, written)
    doc["source"] = str(path)
    return doc


def _finish_tool(doc, path, written):
    """Derive the values emitters use: kerf width, S values, pass depths.  `written(key)`: the file and
    place of a material setting, for the messages."""
    tool, mat = doc["tool"], doc["material"]
    mat.setdefault("passes", 1)
    mat.setdefault("air_assist", False)
    if tool["kind"] == "laser":
        for key in ("power_pct", "feed_mm_min", "kerf_mm"):
            if key not in mat:
                raise InputError(*written(key), "missing laser setting")
        tool.setdefault("laser_mode", True)
        tool.setdefault("power_mode", "M4")
        if tool["power_mode"] not in ("M3", "M4"):
            raise InputError(path, "[tool] power_mode", f"expected 'M3' or 'M4', got {tool['power_mode']!r}")
        if "max_s" not in tool:
            raise InputError(path, "[tool] max_s", "missing maximum S value")
        tool["kerf_mm"] = float(mat.pop("kerf_mm"))     # one place only: tool.kerf_mm
        mat["power_s"] = round(tool["max_s"] * mat["power_pct"] / 100.0, 3)
        mat.setdefault("engrave_power_pct", 10.0)
        mat.setdefault("engrave_feed_mm_min", mat["feed_mm_min"])
        mat["engrave_power_s"] = round(tool["max_s"] * mat["engrave_power_pct"] / 100.0, 3)
        mat["frame_power_s"] = round(tool["max_s"] * doc["cam"]["frame_power_pct"] / 100.0, 3)
        if mat["feed_mm_min"] > doc["machine"]["max_feed_mm_min"]:
            raise InputError(*written("feed_mm_min"), f"value {mat['feed_mm_min']} exceeds the machine's "
                             f"max_feed_mm_min {doc['machine']['max_feed_mm_min']}")
    else:
        for key in ("rpm", "feed_mm_min", "plunge_mm_min", "step_down_mm"):
            if key not in mat:
                raise InputError(*written(key), "missing router setting")
        if "tool_diameter_mm" not in tool:
            raise InputError(path, "[tool] tool_diameter_mm", "missing tool diameter")
        tool["kerf_mm"] = float(tool["tool_diameter_mm"])
        lo, hi = tool.get("rpm_min", 0), tool.get("rpm_max", mat["rpm"])
        if not lo <= mat["rpm"] <= hi:
            raise InputError(*written("rpm"), f"value {mat['rpm']} outside the spindle's range [{lo}, {hi}]")
        depth = float(doc["sheet"]["thickness"])
        tab_level = depth - float(doc["cam"]["tab_height_mm"]) if int(doc["cam"].get("tabs", 0)) > 0 else None
        mat["pass_depths_mm"] = pass_depths(depth, float(mat["step_down_mm"]), tab_level)
        mat["passes"] = len(mat["pass_depths_mm"])
    if doc["cam"]["spacing_mm"] < tool["kerf_mm"]:
        raise InputError(path, "[cam] spacing_mm", f"value {doc['cam']['spacing_mm']} is less than the kerf "
                         f"{tool['kerf_mm']} mm: neighbouring cuts would eat into parts")


def pass_depths(thickness, step_down, tab_level=None):
    """Cut depths (positive, mm below the top) of each step-down pass, the last 0.2 mm below the sheet
    so the part comes free.  Equal steps no deeper than step_down; with tabs, one pass ends exactly at
    the tabs' top (`tab_level` below the top) so that only the passes below it cross the tabs."""
    through = thickness + 0.2

    def steps(a, b):
        n = max(1, math.ceil((b - a) / step_down - 1e-9))
        return [round(a + (b - a) * (k + 1) / n, 4) for k in range(n)]

    if tab_level is None or not 0 < tab_level < through:
        return steps(0.0, through)
    return steps(0.0, tab_level) + steps(tab_level, through)
