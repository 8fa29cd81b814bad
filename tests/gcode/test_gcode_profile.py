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


MATERIAL = PROFILE_DIR.parent / "materials" / "plywood-3mm.toml"


@pytest.mark.parametrize("edit, complaint", [
    (("power_pct = 100.0", "power_pct = 150.0"), "[laser] power_pct: value 150.0 out of range [0.0, 100.0]"),
    (("kerf_mm = 0.20", ""), "[laser] kerf_mm: missing laser setting"),
    (("feed_mm_min = 400.0", "feed_mm_min = 90000.0"),
     "[laser] feed_mm_min: value 90000.0 exceeds the machine's max_feed_mm_min 6000.0")])
def test_a_material_files_bad_value_names_the_material_file(tmp_path, edit, complaint):
    # before: each named the profile (grbl-laser.toml), where no such line is
    mat = tmp_path / "mine.toml"
    text = MATERIAL.read_text()
    assert edit[0] in text
    mat.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError) as e:
        resolve_profile("grbl-laser", material=str(mat))
    assert str(e.value) == f"{mat}: {complaint}"


def test_the_profiles_own_material_value_names_the_profile(tmp_path):
    prof = tmp_path / "p.toml"
    prof.write_text((PROFILE_DIR / "grbl-laser.toml").read_text() + "\n[material]\npower_pct = 150.0\n")
    with pytest.raises(InputError) as e:
        resolve_profile(prof)
    assert str(e.value) == f"{prof}: [material] power_pct: value 150.0 out of range [0.0, 100.0]"
    prof.write_text((PROFILE_DIR / "grbl-laser.toml").read_text() + "\n[material]\npower_pct = 55.0\n")
    assert resolve_profile(prof)["material"]["power_pct"] == 55.0  # the profile's value overrides the file's
