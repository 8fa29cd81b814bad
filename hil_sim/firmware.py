"""Finding (and when missing, building) the firmware's sim port binary `kerf-fw-sim`."""
import os
import shutil
import subprocess
from pathlib import Path

from host.errors import InputError, MachineFault

REPO = Path(__file__).resolve().parents[1]
SIM_BINARY = REPO / "firmware" / "build" / "sim" / "kerf-fw-sim"
NVS_BYTES = 2048  # the sim port's store (firmware/ports/sim/sim_main.c NVS_SIZE)


def find_firmware(build=True):
    """Path of the sim port binary; runs `make -C firmware sim` once when it is missing.

    `KERF_FW_SIM` in the environment names another binary (e.g. an installed one)."""
    override = os.environ.get("KERF_FW_SIM")
    if override:
        path = Path(override)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise MachineFault(f"KERF_FW_SIM={override}: not an executable file")
        return path
    if SIM_BINARY.is_file() and os.access(SIM_BINARY, os.X_OK):
        return SIM_BINARY
    if not build:
        raise MachineFault(f"{SIM_BINARY}: firmware sim port not built (run `make -C firmware sim`)")
    if not (REPO / "firmware" / "Makefile").is_file():
        raise MachineFault(f"{REPO / 'firmware' / 'Makefile'}: missing, cannot build the firmware sim port")
    if shutil.which("make") is None or shutil.which("gcc") is None and shutil.which("cc") is None:
        raise MachineFault("cannot build the firmware sim port: make and a C compiler (gcc) are needed")
    done = subprocess.run(["make", "-C", str(REPO / "firmware"), "sim"], capture_output=True, text=True)
    if done.returncode != 0 or not SIM_BINARY.is_file():
        last = (done.stderr.strip().splitlines() or done.stdout.strip().splitlines() or ["no output"])[-1]
        raise MachineFault(f"building the firmware sim port failed (make -C firmware sim): {last}")
    return SIM_BINARY


def check_nvs_file(path):
    """An --nvs file must be the sim port's store or not exist yet (the port refuses others too, exit 2): `kerf sim
    --nvs pieces.json` had made the pieces 2048 bytes of store."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, "is a folder, not a controller store file")
    if not path.parent.is_dir():
        raise InputError(path, None, f"no such folder {path.parent}")
    if path.exists() and path.stat().st_size not in (0, NVS_BYTES):
        raise InputError(path, None, f"not a controller store ({path.stat().st_size} bytes, expected {NVS_BYTES}): "
                         "not overwritten")
