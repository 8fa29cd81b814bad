"""Machine profiles (TOML): values of the wrong kind are refused, naming the file and the key."""
import pytest

from gcode.profile import PROFILE_DIR, resolve_profile
from host.errors import InputError


@pytest.mark.parametrize("table, line, complaint", [
    ("material", "passes = 2.5", "[material] passes: expected a whole number, got 2.5"),   # before: 2 passes cut
    ("cam", "bridges = 1.5", "[cam] bridges: expected a whole number, got 1.5"),
    ("cam", "nest_rounds = 2.5", "[cam] nest_rounds: expected a whole number, got 2.5"),
    ("tool", 'laser_mode = "no"', "[tool] laser_mode: expected true or false, got 'no'"),  # before: taken as on
    ("material", 'air_assist = "yes"', "[material] air_assist: expected true or false, got 'yes'")])
def test_profile_values_of_the_wrong_kind(tmp_path, table, line, complaint):
    text = (PROFILE_DIR / "grbl-laser.toml").read_text()
    key = line.split()[0]
    rows = [r for r in text.splitlines() if r.split(" ")[0] != key]
    at = rows.index(f"[{table}]") + 1 if f"[{table}]" in rows else len(rows)
    if at == len(rows):
        rows.append(f"[{table}]")
        at += 1
    rows.insert(at, line)
    prof = tmp_path / "p.toml"
    prof.write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError) as e:
        resolve_profile(prof)
    assert str(e.value) == f"{prof}: {complaint}"
    assert resolve_profile("grbl-laser")["material"]["passes"] >= 1  # the shipped one reads
