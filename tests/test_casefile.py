"""Case files: loading, defaults, resolved output, and every class of input error."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from pysphysics.case_reference import reference_markdown
from pysphysics.derived import min_wall_layers
from pysphysics.io import keys, schema
from pysphysics.io.casefile import Case, CaseError, Override, load_case, parse_override

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path, overrides=()) -> str:
    with pytest.raises(CaseError) as info:
        load_case(path, overrides)
    message = str(info.value)
    assert "\n" not in message, "a CaseError message is one paragraph"
    return message


# --------------------------------------------------------------------------
# shipped cases, defaults, output
# --------------------------------------------------------------------------
def test_dambreak_case_loads():
    case = load_case(CASES / "dambreak_2d.toml")
    assert case.source == CASES / "dambreak_2d.toml"
    assert case.case.generator == "dambreak" and case.case.dimensions == 2
    assert case.case.end_time == 1.0
    d = case.dambreak
    assert (d.tank_length, d.tank_height, d.column_width, d.column_height) == (4.0, 4.0, 1.0, 2.0)
    assert case.resolution.dx == pytest.approx(d.column_width / 50)
    assert case.output.interval == 0.05
    assert case.physics.artificial.alpha == 0.05
    assert case.still_water is None  # the unselected generator does not apply
    assert case.time.verlet is None
    assert case.warnings == ()


def test_still_water_case_loads():
    case = load_case(CASES / "still_water_2d.toml")
    sw = case.still_water
    assert (sw.tank_length, sw.water_depth, sw.tank_height) == (1.0, 0.5, 0.7)
    assert sw.water_depth / case.resolution.dx == pytest.approx(40)
    assert case.case.end_time == 2.0 and case.output.interval == 0.1
    assert case.dambreak is None


def test_defaults_filled(tmp_path):
    case = load_case(write(tmp_path, ""))
    for k in schema.iter_keys():
        sec = schema.find_section(k.path.rsplit(".", 1)[0])
        if sec.when is None or schema.find_key(sec.when[0]).default == sec.when[1]:
            assert case.get(k.path) == k.default, k.path
    assert case.case.name == "dambreak_2d"
    assert case.time.integrator == "symplectic" and case.time.dt_min == 1e-8
    assert case.boundaries.layers == 0 and case.output.directory == ""


def test_int_accepted_for_float(tmp_path):
    case = load_case(write(tmp_path, "[dambreak]\ntank_length = 5\n"))
    assert case.dambreak.tank_length == 5.0
    assert isinstance(case.dambreak.tank_length, float)


def test_access_api(tmp_path):
    case = load_case(CASES / "dambreak_2d.toml")
    assert case.get("resolution.dx") == case.resolution.dx == case["resolution"]["dx"]
    assert case.get("physics.artificial").alpha == 0.05
    with pytest.raises(KeyError, match="did you mean 'resolution.dx'"):
        case.get("resolution.ddx")
    with pytest.raises(KeyError, match="used only when case.generator"):
        case.get("still_water.water_depth")
    with pytest.raises(AttributeError, match="did you mean 'dx'"):
        case.resolution.ddx
    with pytest.raises(AttributeError):
        case.resolution.dx = 1.0  # frozen
    assert pickle.loads(pickle.dumps(case)) == case
    assert hash(case) == hash(load_case(CASES / "dambreak_2d.toml"))


@pytest.mark.parametrize("name", ["dambreak_2d.toml", "still_water_2d.toml"])
def test_to_toml_round_trips(tmp_path, name):
    case = load_case(CASES / name, ["time.integrator=verlet", "physics.kernel=cubic_spline"])
    text = case.to_toml()
    again = load_case(write(tmp_path, text))
    assert again == case
    assert again.to_dict() == case.to_dict()
    assert again.time.verlet.euler_every == 40
    assert "--set time.integrator=verlet" in text  # provenance in the header
    assert Case.from_dict(case.to_dict()) == case


def test_to_toml_has_every_applicable_key():
    case = load_case(CASES / "dambreak_2d.toml")
    text = case.to_toml()
    assert "[still_water]" not in text and "[time.verlet]" not in text
    assert "tank_width = 1.0" in text  # 3D-only keys are written too
    assert "dt_min = 1e-08" in text


# --------------------------------------------------------------------------
# file-level errors
# --------------------------------------------------------------------------
def test_missing_file(tmp_path):
    msg = error_of(tmp_path / "nope.toml")
    assert "nope.toml" in msg and "does not exist" in msg


def test_missing_file_suggests_close_name():
    msg = error_of(CASES / "dambrake_2d.toml")
    assert "did you mean" in msg and "dambreak_2d.toml" in msg
    assert "dambreak_2d.toml" in error_of(CASES / "dambreak_2d")


def test_directory_is_not_a_case(tmp_path):
    assert "is a directory" in error_of(tmp_path)


def test_malformed_toml_reports_line_and_column(tmp_path):
    path = write(tmp_path, "[resolution]\ndx = 0.02.\n")
    msg = error_of(path)
    assert str(path) in msg and "not valid TOML" in msg
    assert "line 2" in msg and "column" in msg
    assert "dx = 0.02." in msg  # the offending line is quoted


def test_not_utf8(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b"[case]\nname = \"\xff\"\n")
    assert "UTF-8" in error_of(path)


# --------------------------------------------------------------------------
# unknown names
# --------------------------------------------------------------------------
def test_unknown_key_did_you_mean(tmp_path):
    path = write(tmp_path, "[resolution]\nddx = 0.01\n")
    msg = error_of(path)
    assert str(path) in msg and "resolution.ddx" in msg and "0.01" in msg
    assert "did you mean 'resolution.dx'?" in msg


def test_key_in_wrong_table_points_to_right_one(tmp_path):
    msg = error_of(write(tmp_path, "[fluid]\ndx = 0.01\n"))
    assert "fluid.dx" in msg and "did you mean 'resolution.dx'?" in msg
    msg = error_of(write(tmp_path, "dx = 0.01\n"))
    assert "top level" in msg and "did you mean 'resolution.dx'?" in msg


def test_unknown_section_did_you_mean(tmp_path):
    path = write(tmp_path, "[resolutoin]\ndx = 0.01\n")
    msg = error_of(path)
    assert str(path) in msg and "[resolutoin]" in msg and "did you mean '[resolution]'?" in msg
    msg = error_of(write(tmp_path, "[physics.artifical]\nalpha = 0.1\n"))
    assert "did you mean '[physics.artificial]'?" in msg


def test_value_where_table_expected_and_back(tmp_path):
    assert "[resolution] must be a table" in error_of(write(tmp_path, "resolution = 3\n"))
    assert "must be a table" in error_of(write(tmp_path, "[[resolution]]\ndx = 0.1\n"))
    assert "resolution.dx must be a value" in error_of(write(tmp_path, "[resolution]\ndx = {a = 1}\n"))


# --------------------------------------------------------------------------
# types, choices, ranges
# --------------------------------------------------------------------------
@pytest.mark.parametrize("text, key, given, expected", [
    ('[resolution]\ndx = "0.02"\n', "resolution.dx", '"0.02"', "a number (float) in m"),
    ("[resolution]\ndx = true\n", "resolution.dx", "true", "a number"),
    ("[time.verlet]\neuler_every = 40.5\n", "time.verlet.euler_every", "40.5", "an integer"),
    ("[case]\ndimensions = 2.0\n", "case.dimensions", "2.0", "an integer"),
    ("[case]\nname = 3\n", "case.name", "3", "a string"),
    ("[physics]\nkernel = 1\n", "physics.kernel", "1", "a string"),
    ("[fluid]\nrho0 = nan\n", "fluid.rho0", "nan", "finite"),
])
def test_wrong_type(tmp_path, text, key, given, expected):
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg and key in msg and given in msg and expected in msg
    assert "wrong type" in msg


def test_bad_choice_did_you_mean(tmp_path):
    path = write(tmp_path, '[physics]\nkernel = "wendlnd"\n')
    msg = error_of(path)
    assert str(path) in msg and "physics.kernel" in msg and '"wendlnd"' in msg
    assert '"wendland_c2", "cubic_spline"' in msg and "did you mean 'wendland_c2'?" in msg
    msg = error_of(write(tmp_path, '[time]\nintegrator = "Verlet"\n'))
    assert "did you mean 'verlet'?" in msg


def test_dimensions_must_be_2_or_3(tmp_path):
    msg = error_of(write(tmp_path, "[case]\ndimensions = 1\n"))
    assert "case.dimensions = 1" in msg and "one of 2, 3" in msg


@pytest.mark.parametrize("text, key, given, expected", [
    ("[resolution]\ndx = -0.02\n", "resolution.dx", "-0.02", "> 0 m"),
    ("[resolution]\ndx = 0\n", "resolution.dx", "0.0", "> 0 m"),
    ("[dambreak]\ncolumn_height = -2.0\n", "dambreak.column_height", "-2.0", "> 0 m"),
    ("[case]\nend_time = 0\n", "case.end_time", "0.0", "> 0 s"),
    ("[output]\ninterval = -1\n", "output.interval", "-1.0", "> 0 s"),
    ("[fluid]\ngravity = 0\n", "fluid.gravity", "0.0", "> 0 m/s^2"),
    ("[resolution]\nh_factor = 3.5\n", "resolution.h_factor", "3.5", "1 to 3"),
    ("[fluid]\nc0_coefficient = 0.5\n", "fluid.c0_coefficient", "0.5", "1 to 100"),
    ("[time]\ncfl = 15.0\n", "time.cfl", "15", "<= 10"),
    ("[physics.artificial]\nalpha = -0.1\n", "physics.artificial.alpha", "-0.1", ">= 0"),
    ("[time]\nintegrator = 'verlet'\n[time.verlet]\neuler_every = 0\n", "time.verlet.euler_every", "0", ">= 1"),
    ("[boundaries]\nlayers = -1\n", "boundaries.layers", "-1", ">= 0"),
    ('[case]\nname = "a/b"\n', "case.name", '"a/b"', "letters, digits"),
])
def test_out_of_range(tmp_path, text, key, given, expected):
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg and f"{key} = {given}" in msg and expected in msg


# --------------------------------------------------------------------------
# tables of options that are not selected
# --------------------------------------------------------------------------
def test_table_of_unselected_generator_is_rejected(tmp_path):
    path = write(tmp_path, "[still_water]\nwater_depth = 0.3\n")
    msg = error_of(path)
    assert str(path) in msg and "[still_water]" in msg and "still_water.water_depth" in msg
    assert 'case.generator = "dambreak" (the default)' in msg


def test_table_of_unselected_method_is_rejected(tmp_path):
    msg = error_of(write(tmp_path, "[time.verlet]\neuler_every = 20\n"))
    assert "[time.verlet]" in msg and 'time.integrator = "verlet"' in msg
    msg = error_of(write(tmp_path, '[physics]\nviscosity = "none"\n[physics.artificial]\nalpha = 0.1\n'))
    assert "[physics.artificial]" in msg and 'physics.viscosity = "none"' in msg


def test_switching_option_by_override_ignores_old_table_with_warning():
    case = load_case(CASES / "dambreak_2d.toml", ["physics.viscosity=none"])
    assert case.physics.artificial is None
    assert len(case.warnings) == 1 and "[physics.artificial]" in case.warnings[0]
    case = load_case(CASES / "dambreak_2d.toml", ["case.generator=still_water", "resolution.dx=0.01"])
    assert case.dambreak is None and case.still_water.water_depth == 0.6
    assert "[dambreak]" in case.warnings[0]


def test_override_of_unselected_table_is_rejected():
    msg = error_of(CASES / "dambreak_2d.toml", ["time.verlet.euler_every=20"])
    assert "--set time.verlet.euler_every=20" in msg and "--set time.integrator=verlet" in msg
    case = load_case(CASES / "dambreak_2d.toml", ["time.integrator=verlet", "time.verlet.euler_every=20"])
    assert case.time.verlet.euler_every == 20


def test_3d_keys_accepted_in_2d(tmp_path):
    case = load_case(write(tmp_path, "[dambreak]\ncolumn_depth = 5.0\n"))  # wider than the tank: 2D ignores it
    assert case.dambreak.column_depth == 5.0


# --------------------------------------------------------------------------
# cross-field checks
# --------------------------------------------------------------------------
@pytest.mark.parametrize("text, keys", [
    ("[dambreak]\ncolumn_width = 5.0\n", ["dambreak.column_width = 5.0", "dambreak.tank_length = 4.0"]),
    ("[dambreak]\ncolumn_height = 4.0\n", ["dambreak.column_height = 4.0", "dambreak.tank_height = 4.0"]),
    ("[case]\ndimensions = 3\n[dambreak]\ncolumn_depth = 1.5\n",
     ["dambreak.column_depth = 1.5", "dambreak.tank_width = 1.0"]),
    ('[case]\ngenerator = "still_water"\n[still_water]\nwater_depth = 1.2\n',
     ["still_water.water_depth = 1.2", "still_water.tank_height = 1.2"]),
])
def test_water_outside_tank(tmp_path, text, keys):
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    for k in keys:
        assert k in msg


def test_water_column_filling_the_tank_length_is_allowed(tmp_path):
    assert load_case(write(tmp_path, "[dambreak]\ncolumn_width = 4.0\n")).dambreak.column_width == 4.0


@pytest.mark.parametrize("text, key", [
    ("[resolution]\ndx = 0.6\n", "dambreak.column_width"),
    ("[dambreak]\ncolumn_height = 0.06\n", "dambreak.column_height"),
    ("[case]\ndimensions = 3\n[dambreak]\ncolumn_depth = 0.07\n", "dambreak.column_depth"),
    ('[case]\ngenerator = "still_water"\n[still_water]\nwater_depth = 0.07\n', "still_water.water_depth"),
])
def test_dx_too_coarse(tmp_path, text, key):
    msg = error_of(write(tmp_path, text))
    assert "too coarse" in msg and key in msg and "resolution.dx" in msg and "at least 4" in msg


def test_dx_exactly_four_particles_is_allowed(tmp_path):
    case = load_case(write(tmp_path, "[resolution]\ndx = 0.02\n[dambreak]\ncolumn_height = 0.08\n"))
    assert case.dambreak.column_height == 0.08


def test_walls_thinner_than_kernel_support(tmp_path):
    path = write(tmp_path, "[boundaries]\nlayers = 2\n")
    msg = error_of(path)
    assert str(path) in msg and "boundaries.layers = 2" in msg
    assert "thinner than the kernel support" in msg and "at least 4 layers" in msg  # 2 * 1.7 -> 4
    assert load_case(write(tmp_path, "[boundaries]\nlayers = 4\n")).boundaries.layers == 4
    assert min_wall_layers(1.7) == 4 and min_wall_layers(2.0) == 4
    assert min_wall_layers(1.0) == 2


def test_output_interval_longer_than_run_warns():
    case = load_case(CASES / "dambreak_2d.toml", ["output.interval=2"])
    assert any("output.interval" in w for w in case.warnings)


# --------------------------------------------------------------------------
# overrides
# --------------------------------------------------------------------------
def test_parse_override_values():
    assert parse_override("resolution.dx=0.01") == Override("resolution.dx", 0.01, "0.01")
    assert parse_override(" time.verlet.euler_every = 50 ").value == 50
    assert parse_override("physics.kernel=cubic_spline").value == "cubic_spline"  # bare string
    assert parse_override('physics.kernel="cubic_spline"').value == "cubic_spline"
    assert parse_override("output.directory=runs/a b").value == "runs/a b"
    assert parse_override("output.directory=").value == ""
    assert parse_override("a.b=1\nc = 2").value == "1\nc = 2"  # no second key smuggled in
    for bad in ["resolution.dx", "=1", "a..b=1", "a b=1"]:
        with pytest.raises(CaseError, match="--set"):
            parse_override(bad)


def test_overrides_apply():
    case = load_case(CASES / "dambreak_2d.toml",
                     ["resolution.dx=0.01", "physics.kernel=cubic_spline", "case.name=2024",
                      "output.directory=runs/x"])
    assert case.resolution.dx == 0.01 and case.physics.kernel == "cubic_spline"
    assert case.case.name == "2024"  # string keys take the text as typed
    assert case.output.directory == "runs/x"
    assert [o.key for o in case.overrides] == ["resolution.dx", "physics.kernel", "case.name",
                                               "output.directory"]
    assert load_case(CASES / "dambreak_2d.toml", "resolution.dx=0.01").resolution.dx == 0.01
    assert load_case(CASES / "dambreak_2d.toml", ["dambreak.tank_length=5"]).dambreak.tank_length == 5.0


def test_override_replaces_a_bad_file_value(tmp_path):
    path = write(tmp_path, "[resolution]\ndx = -1.0\n")
    assert "resolution.dx = -1.0" in error_of(path)
    assert load_case(path, ["resolution.dx=0.01"]).resolution.dx == 0.01


def test_later_override_wins_and_with_overrides():
    base = load_case(CASES / "dambreak_2d.toml", ["resolution.dx=0.01"])
    case = base.with_overrides(["resolution.dx=0.005"])
    assert base.resolution.dx == 0.01 and case.resolution.dx == 0.005
    assert len(case.overrides) == 2


@pytest.mark.parametrize("spec, parts", [
    ("resolution.dx=-1", ["resolution.dx = -1.0", "> 0 m"]),
    ("resolution.dx=abc", ["resolution.dx", '"abc"', "a number"]),
    ("physics.kernel=wendlnd", ['"wendlnd"', "did you mean 'wendland_c2'?"]),
    ("resolution.ddx=0.01", ["unknown key 'resolution.ddx'", "did you mean 'resolution.dx'?"]),
    ("dx=0.01", ["did you mean 'resolution.dx'?"]),
    ("physics=1", ["is a table"]),
    ("time.verlet.euler_every=2.5", ["an integer", "2.5"]),
    ("resolution.dx=0.5", ["too coarse", "dambreak.column_width"]),
    ("boundaries.layers=1", ["thinner than the kernel support"]),
])
def test_override_errors_name_the_override(spec, parts):
    msg = error_of(CASES / "dambreak_2d.toml", [spec])
    assert f"--set {spec}" in msg and "dambreak_2d.toml" in msg
    for p in parts:
        assert p in msg


def test_cross_field_error_from_file_value_names_file_only(tmp_path):
    path = write(tmp_path, "[dambreak]\ncolumn_width = 5.0\n")
    msg = error_of(path, ["resolution.dx=0.01"])  # the override is not involved
    assert msg.startswith(f"case file '{path}'") and "--set" not in msg


def test_from_dict_validates():
    with pytest.raises(CaseError, match="did you mean 'resolution.dx'"):
        Case.from_dict({"resolution": {"ddx": 1.0}})
    assert Case.from_dict({}).resolution.dx == 0.02


# --------------------------------------------------------------------------
# schema and generated documentation
# --------------------------------------------------------------------------
def test_schema_is_consistent():
    keys.assemble(schema.SCHEMA)  # raises on inconsistent declarations
    paths = [k.path for k in schema.iter_keys()]
    assert len(paths) == len(set(paths))
    for k in schema.iter_keys():
        assert k.doc, f"{k.path} needs a description"


def test_a_key_without_unit_or_description_is_refused():
    # a number must state its unit ("-" when dimensionless); every key needs a description
    with pytest.raises(ValueError, match="declare its unit"):
        keys.key("length", float, 1.0, doc="a length")
    with pytest.raises(ValueError, match="declare its unit"):
        keys.key("points", keys.FloatVector(), (), doc="some points")
    with pytest.raises(ValueError, match="needs a one-line description"):
        keys.key("length", float, 1.0, "m")
    assert keys.key("count", int, 1, doc="how many").unit == "-"
    for k in schema.iter_keys():
        assert k.unit, k.path


def test_vector_type_is_checked():
    k = keys.key("origin", keys.FloatVector(3), (0.0, 0.0, 0.0), "m", "a point")
    assert k.coerce([1, 2.5, 3]) == (1.0, 2.5, 3.0)
    with pytest.raises(keys.TypeMismatch, match="3 are required"):
        k.coerce([1.0, 2.0])
    with pytest.raises(keys.TypeMismatch, match="not a number"):
        k.coerce([1.0, "x", 2.0])


def test_reference_doc_is_up_to_date():
    committed = (ROOT / "docs" / "case_reference.md").read_text(encoding="utf-8")
    assert committed == reference_markdown(), (
        "docs/case_reference.md is stale: run `python -m pysphysics.case_reference > docs/case_reference.md`")


def test_reference_doc_mentions_every_key():
    text = reference_markdown()
    for sec in schema.iter_sections():
        if sec.path:
            assert f"## `[{sec.path}]`" in text
            for name in sec.keys:
                assert f"| `{name}` |" in text
