"""Short libFuzzer runs (ASan + UBSan) of the firmware's parsers, the same targets as
`make fuzz` (firmware/fuzz/): the G-code line parser, the '$' parser and the Modbus RTU
frame handling, each on the real core with the fuzz HAL, from the seed corpus.

UBSan reports every undefined-behaviour site it reaches and goes on; ASan errors, crashes
and hangs stop the run. A finding fails the test with its reproducer, unless it is one
already known and still open in the core (OPEN_FINDINGS): then the
test is marked xfail naming it, so a fix shows up as XPASS and any new finding still fails."""
import base64
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "firmware" / "build" / "fuzz"
SEEDS = REPO / "firmware" / "fuzz" / "corpus"
SECONDS = 6

# (source file, what) of known open findings in the core, with their inputs in the issue notes.
# Fixed since: gcode.c G10 P>255, system.c $-N=, motion.c G4 P>4294 s, settings.c $N=huge,
# motion.c NaN arc segment counts, stepper.c targets past 2^23 steps (G0X18888888, G28Z6309760),
# stepper.c a slow cruise far from a long block's end ($J=G91X51899F1): segment preparation hung.
OPEN_FINDINGS = set()


@pytest.fixture(scope="module")
def fuzz_binaries():
    lock = REPO / "firmware" / "build" / ".fuzz.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    run = subprocess.run(["flock", str(lock), "make", "-s", "-j2", "fuzz-build"], cwd=REPO, capture_output=True,
                         text=True, timeout=900)
    if run.returncode != 0 and shutil.which("clang") is None:
        pytest.skip("clang (libFuzzer) could not be installed: " + run.stderr.strip()[-200:])
    assert run.returncode == 0, run.stdout + run.stderr
    return OUT


def findings_of(log):
    """Every (source file, what) the sanitizers and libFuzzer reported in a log."""
    found = set()
    for m in re.finditer(r"firmware/(?:core|fuzz)/(\w+\.c):\d+:\d+: runtime error: (.*)", log):
        what = re.sub(r"^\S+ (?=is outside)", "", m.group(2).strip())
        found.add((m.group(1), what))
    if "ERROR: libFuzzer: timeout" in log:
        stack = log[log.index("ERROR: libFuzzer: timeout"):]
        frames = re.findall(r"in (\w+) \S*firmware/core/(\w+\.c)\b", stack)  # innermost first
        # A hang in the segment-preparation loop stops anywhere in it, inlined callers included.
        prep = [f for f in frames if f[0] == "st_prep_buffer"]
        frame = (prep or frames or [("?", "?")])[0]
        found.add((frame[1], f"timeout in {frame[0]}"))
    m = re.search(r"SUMMARY: AddressSanitizer: (\S+) \S*firmware/\S*?(\w+\.c):\d+", log)
    if m:
        found.add((m.group(2), m.group(1)))
    elif "ERROR: AddressSanitizer" in log or "deadly signal" in log:
        found.add(("?", "crash"))
    return found


@pytest.mark.parametrize("target", ["fuzz_gcode_line", "fuzz_system_line", "fuzz_modbus_frame"])
def test_fw_fuzz_short_run(fuzz_binaries, target, tmp_path):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    env = dict(os.environ, UBSAN_OPTIONS="halt_on_error=0:print_stacktrace=0")
    run = subprocess.run(
        [str(fuzz_binaries / target), f"-max_total_time={SECONDS}", "-timeout=5", "-seed=1",
         "-rss_limit_mb=1024", f"-artifact_prefix={tmp_path}/", str(corpus), str(SEEDS / target)],
        capture_output=True, text=True, timeout=SECONDS + 60, env=env)
    log = run.stderr
    found = findings_of(log)
    if run.returncode == 0 and not found:
        assert re.search(r"Done \d+ runs", log), log[-2000:]
        return
    artifacts = sorted(tmp_path.glob("crash-*")) + sorted(tmp_path.glob("timeout-*")) + sorted(tmp_path.glob("leak-*"))
    repro = base64.b64encode(artifacts[0].read_bytes()).decode() if artifacts else "(none)"
    message = f"{target}: {sorted(found)}; stopping input (base64) {repro}"
    if found and found <= OPEN_FINDINGS:
        pytest.xfail("known open findings: " + message)
    pytest.fail(message + "\n" + log[-3000:])
