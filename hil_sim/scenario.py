"""Fault scenarios: a TOML file of events at simulated times, read into plain dicts.

```toml
seed = 7                       # optional: overrides the cell's seed
[settle]                       # optional: how free pieces settle before the photo
shift_mm = 0.08                # largest shift of a piece
turn_deg = 0.15                # largest turn

[[fault]]
at = 2.5                       # simulated seconds (trace time) when it happens
kind = "door-open"             # see KINDS
duration = 1.0                 # optional: undone this many simulated seconds after it took effect
```

Kinds and their own keys: `serial-noise` (drop_rate, corrupt_rate, direction = both|to_fw|to_host),
`disconnect` (duration: the cable is plugged back in after it), `reset` (firmware soft reset via
its reset input), `power-loss` (off_s: seconds without power; everything but the nvs is lost),
`door-open`, `estop`, `limit` (axis = x|y|z), `probe`, `modbus-silent` (the cell I/O device stops
answering), `modbus-freeze` (its heartbeat stops), `extraction-fail`, `camera-dark` (gain, default
0.05), `camera-blur` (sigma_px, default 6). Camera faults have no time: they spoil the photograph.
"""
import tomllib
from pathlib import Path

from host.errors import InputError

KINDS = {
    "serial-noise": {"drop_rate": float, "corrupt_rate": float, "direction": str},
    "disconnect": {},
    "reset": {},
    "power-loss": {"off_s": float},
    "door-open": {},
    "estop": {},
    "limit": {"axis": str},
    "probe": {},
    "modbus-silent": {},
    "modbus-freeze": {},
    "extraction-fail": {},
    "camera-dark": {"gain": float},
    "camera-blur": {"sigma_px": float},
}
CAMERA_KINDS = ("camera-dark", "camera-blur")
COMMON = {"at": float, "duration": float, "kind": str}
# (lowest, highest) of each number; TOML also reads nan and inf, and `at = nan` had passed every check
RANGES = {"at": (0.0, 1e6), "duration": (0.0, 1e6), "off_s": (0.0, 1e6), "drop_rate": (0.0, 1.0),
          "corrupt_rate": (0.0, 1.0), "gain": (0.0, 1.0), "sigma_px": (0.0, 100.0),
          "shift_mm": (0.0, 50.0), "turn_deg": (0.0, 180.0)}


def _in_range(path, place, key, value):
    lo, hi = RANGES[key]
    if not lo <= value <= hi:  # false for nan too
        raise InputError(path, place, f"expected a number from {lo:g} to {hi:g}, got {value!r}")


def _number(value, want):
    if want is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if want is str and isinstance(value, str):
        return value
    raise TypeError


def parse_fault(entry, path, index):
    place = f"fault[{index}]"
    if not isinstance(entry, dict):
        raise InputError(path, place, "expected a table")
    kind = entry.get("kind")
    if kind not in KINDS:
        raise InputError(path, f"{place}.kind", f"unknown fault kind {kind!r}; known: {', '.join(KINDS)}")
    allowed = {**COMMON, **KINDS[kind]}
    fault = {"kind": kind, "at": 0.0, "index": index}
    for key, value in entry.items():
        if key not in allowed:
            raise InputError(path, f"{place}.{key}", f"not a setting of a {kind} fault "
                             f"(allowed: {', '.join(sorted(allowed))})")
        try:
            fault[key] = _number(value, allowed[key])
        except TypeError:
            raise InputError(path, f"{place}.{key}", f"expected a {allowed[key].__name__}, got {value!r}") from None
    for key, value in fault.items():
        if key in RANGES:
            _in_range(path, f"{place}.{key}", key, value)
    if kind == "serial-noise" and fault.setdefault("direction", "both") not in ("both", "to_fw", "to_host"):
        raise InputError(path, f"{place}.direction", "is one of both, to_fw, to_host")
    if kind == "limit" and fault.setdefault("axis", "x") not in ("x", "y", "z"):
        raise InputError(path, f"{place}.axis", "is one of x, y, z")
    return fault


def parse_scenario(doc, path="scenario"):
    """A scenario dict: {'seed': int|None, 'settle': {...}, 'faults': [fault…] (sorted by time),
    'camera': [camera faults]}."""
    unknown = set(doc) - {"seed", "settle", "fault"}
    if unknown:
        raise InputError(path, sorted(unknown)[0], "unknown key (known: seed, settle, fault)")
    seed = doc.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise InputError(path, "seed", f"expected a non-negative integer, got {seed!r}")
    settle = doc.get("settle", {})
    if not isinstance(settle, dict) or set(settle) - {"shift_mm", "turn_deg"}:
        raise InputError(path, "settle", "a table with shift_mm and turn_deg")
    for k, v in settle.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            raise InputError(path, f"settle.{k}", f"expected a number, got {v!r}")
        _in_range(path, f"settle.{k}", k, v)
    entries = doc.get("fault", [])
    if not isinstance(entries, list):
        raise InputError(path, "fault", "expected an array of tables ([[fault]])")
    faults = [parse_fault(e, path, i) for i, e in enumerate(entries)]
    timed = sorted((f for f in faults if f["kind"] not in CAMERA_KINDS), key=lambda f: (f["at"], f["index"]))
    return {"seed": seed, "settle": {k: float(v) for k, v in settle.items()}, "faults": timed,
            "camera": [f for f in faults if f["kind"] in CAMERA_KINDS]}


def read_scenario(path):
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, None, f"cannot read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(path, None, f"malformed TOML: {e}") from None
    return parse_scenario(doc, path)


def load_scenario(scenario):
    """None, a path, or an already parsed/raw dict -> a parsed scenario."""
    if scenario is None:
        return parse_scenario({})
    if isinstance(scenario, dict):
        return scenario if "faults" in scenario and "camera" in scenario else parse_scenario(scenario)
    return read_scenario(scenario)
