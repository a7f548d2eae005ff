"""The contract with a machine (check_contract.py): units, the machine line, sensor and
drives bindings, roles; positioned diagnostics at check time, from Python, the loader and
the CLI. The exact message of every error code is in the malformed corpus (contract_*)."""

from __future__ import annotations

import dataclasses
import hashlib
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import digfuzz
from digfuzz.cli import main
from digfuzz.contract import load_profile, profile_names
from digfuzz.dsl import check, check_contract, format_ruleset, load, parse, parse_checked
from digfuzz.dsl.ast import MachineDecl, RoleDecl
from digfuzz.errors import SemanticError
from digfuzz.rulesets import path as shipped
from tests.profile import examples
from tests.strategies import identifiers

# What arm_digging.fz binds on the lab rig, by declaration. The test builds its bound text
# from this table, whatever bindings the shipped file carries itself.
SENSORS = {"p2": "boom.p_head", "p3": "arm.p_head", "p4": "bucket.p_head", "θ2": "boom.theta",
           "θ3": "arm.theta", "θ4": "bucket.theta", "Δp2": "boom.dp_head",
           "Δp3": "arm.dp_head", "Δp4": "bucket.dp_head"}
CHANNELS = {"Δx": "tip.dx", "Δz": "tip.dz", "Δvx": "tip.dvx", "Δvz": "tip.dvz"}
ROLES = {"give_up": "return_to_start", "tries": "tries", "obstacle": "obstacle"}


def bound_ruleset():
    """arm_digging.fz with its bindings taken from the tables above (and none of its own)."""
    rs = parse(shipped("arm_digging").read_text(encoding="utf-8"))
    assert {v.name for v in rs.inputs} == set(SENSORS), "the tables miss an input"
    assert {v.name for v in rs.outputs} == set(CHANNELS), "the tables miss an output"
    return dataclasses.replace(
        rs, machine=MachineDecl("lab"),
        inputs=tuple(dataclasses.replace(v, sensor=SENSORS[v.name]) for v in rs.inputs),
        outputs=tuple(dataclasses.replace(v, drives=CHANNELS[v.name]) for v in rs.outputs),
        roles=tuple(RoleDecl(role, target) for role, target in ROLES.items()))


BOUND = bound_ruleset()
BOUND_TEXT = format_ruleset(BOUND)
WORDS = set(re.findall(r"\w+", BOUND_TEXT))


def errors(diagnostics):
    return [d for d in diagnostics if d.severity == "error"]


def line_of(text: str, start: str) -> int:
    return next(i for i, line in enumerate(text.split("\n"), 1) if line.startswith(start))


def rename_everywhere(text: str, old: str, new: str) -> str:
    """Every use of `old` as a whole word, but not a role's own name (`role obstacle =`)
    nor part of a dotted signal or channel name."""
    return re.sub(rf"(?<!role )(?<![\w.]){re.escape(old)}(?![\w.])", new, text)


def test_the_bound_ruleset_passes_its_contract():
    diagnostics = check(parse(BOUND_TEXT, "bound.fz"), machine="lab")
    assert errors(diagnostics) == []
    assert errors(check_contract(parse(BOUND_TEXT), load_profile("lab"))) == []


# --- renames ---------------------------------------------------------------------------------

DECLARED = [v.name for v in BOUND.inputs + BOUND.outputs] + [f.name for f in BOUND.facts]
NEW_NAMES = identifiers().filter(lambda s: s not in WORDS)


@settings(max_examples=examples(30))
@given(st.sampled_from(DECLARED), NEW_NAMES)
def test_renaming_one_declaration_never_passes(old, new):
    """The references are left as they were: the check fails with positioned errors (an
    unknown name, a role bound to nothing), and only through the normal path."""
    def renamed(decls):
        return tuple(dataclasses.replace(d, name=new) if d.name == old else d for d in decls)

    rs = dataclasses.replace(BOUND, inputs=renamed(BOUND.inputs), outputs=renamed(BOUND.outputs),
                             facts=renamed(BOUND.facts))
    text = format_ruleset(rs)
    found = errors(check(parse(text, "renamed.fz"), machine="lab"))
    assert found and any(d.span.line > 0 for d in found)
    with pytest.raises(SemanticError) as info:
        parse_checked(text, "renamed.fz", machine="lab")
    assert info.value.first.span.line > 0


@settings(max_examples=examples(30))
@given(st.sampled_from(DECLARED), NEW_NAMES)
def test_a_consistent_rename_passes_the_contract(old, new):
    """The binding, not the name, connects a declaration to the machine."""
    text = rename_everywhere(BOUND_TEXT, old, new)
    assert text != BOUND_TEXT
    rs = parse(text, "renamed.fz")
    assert errors(check(rs, machine="lab")) == []
    assert errors(check_contract(rs, "lab")) == []


# --- the five cases that motivated the contract ---------------------------------------------


def only_error(text: str, machine="lab"):
    found = errors(check(parse(text, "r.fz"), machine=machine))
    assert len(found) == 1, [d.render(text) for d in found]
    return found[0]


def test_an_input_renamed_without_its_sensor_is_unbound():
    text = rename_everywhere(BOUND_TEXT.replace(" sensor arm.dp_head", ""), "Δp3", "dp_arm")
    d = only_error(text)
    assert (d.code, d.span.line, d.span.col) == ("unbound-input", line_of(text, "input dp_arm"), 1)
    assert d.message == "input dp_arm reads no sensor signal of machine lab"
    assert "`sensor arm.dp_head`" in d.hint  # the closest signal by name and description


def test_an_output_renamed_without_drives_is_unbound():
    text = rename_everywhere(BOUND_TEXT.replace(" drives tip.dvx", ""), "Δvx", "speed")
    d = only_error(text)
    assert (d.code, d.span.line, d.span.col) == ("unbound-output", line_of(text, "output speed"), 1)
    assert "`drives tip.dvx`" in d.hint


@pytest.mark.parametrize("machine_line", [True, False])
def test_a_unit_typo_is_an_error_at_the_unit(machine_line):
    text = BOUND_TEXT.replace("[0, 15] MPa", "[0, 15] Mpa")
    if not machine_line:  # with no machine at all, too
        rs = parse(text)
        text = format_ruleset(dataclasses.replace(
            rs, machine=None, roles=(),
            inputs=tuple(dataclasses.replace(v, sensor=None) for v in rs.inputs),
            outputs=tuple(dataclasses.replace(v, drives=None) for v in rs.outputs)))
    d = only_error(text, machine=None)
    line = line_of(text, "input p3")
    col = text.split("\n")[line - 1].index("Mpa") + 1
    assert (d.code, d.span.line, d.span.col, d.span.end_col) == ("unknown-unit", line, col, col + 3)
    assert (d.message, d.hint) == ("unknown unit 'Mpa'", "did you mean 'MPa'?")


def test_a_pressure_input_without_its_scale():
    text = BOUND_TEXT.replace("from [0, 15] MPa ", "")
    d = only_error(text)
    line = line_of(text, "input p3")
    col = text.split("\n")[line - 1].index("in [0, 1]") + 4
    assert (d.code, d.span.line, d.span.col) == ("missing-scale", line, col)
    assert d.message == ("input p3 has no `from` scale: arm.p_head reports 0 to 2.45e+07 Pa, "
                         "its universe is [0, 1]")
    assert d.hint == "e.g. write `from [0, 24.5] MPa` after the universe"


def test_an_obstacle_fact_named_otherwise_needs_its_role_line():
    text = rename_everywhere(BOUND_TEXT, "obstacle", "hard").replace(
        "role obstacle = hard\n", "")
    d = only_error(text)
    assert (d.code, d.span.line, d.span.col) == ("unbound-role", 2, 1)  # the machine line
    assert d.message == ("no `role obstacle` line: machine lab needs a fact for it (a force "
                         "obstacle is in the way)")
    assert d.hint == "add `role obstacle = hard`"


def test_the_cli_shows_each_case_positioned(tmp_path, capsys):
    f = tmp_path / "r.fz"
    f.write_text(BOUND_TEXT.replace("[0, 15] MPa", "[0, 15] Mpa"), encoding="utf-8")
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    line = line_of(BOUND_TEXT, "input p3")
    assert f"{f}:{line}:" in err and "error: unknown unit 'Mpa' (did you mean 'MPa'?)" in err
    assert "^^^" in err


# --- scales, units, dimensions ------------------------------------------------------------

HEAD = "ruleset r\nmachine lab\nterms lv = uniform S M L\n"
TAIL = """output Δz in [-1, 1] drives tip.dz default 0 uses lv
fact obstacle
event return_to_start
counter tries counts rule 1
role give_up = return_to_start
role tries = tries
role obstacle = obstacle
block b {
  rule 1: if x is L then obstacle and Δz is S
  rule 2: if tries >= 3 and obstacle then return_to_start
  rule 3: if x is S or x is M then Δz is M
}
"""


def contract(input_line: str, tail: str = TAIL, machine="lab"):
    return check(parse(HEAD + input_line + "\n" + tail, "r.fz"), machine=machine)


def test_a_narrow_scale_is_a_warning_that_says_which_end_and_how_much():
    found = contract("input x in [0, 1] from [0, 15] MPa sensor arm.p_head uses lv")
    (d,) = found
    assert (d.severity, d.code, d.span.line, d.span.col) == ("warning", "scale-coverage", 4, 24)
    assert d.message == ("the scale of x (0 to 15 MPa) does not cover arm.p_head (0 to 24.5 "
                         "MPa): it stops 9.5 MPa short at the top")
    assert "`from [0, 24.5] MPa`" in d.hint
    (d,) = contract("input x in [0, 1] from [120, 0] bar sensor arm.p_head uses lv")
    assert d.message == ("the scale of x (0 to 120 bar) does not cover arm.p_head (0 to 245 "
                         "bar): it stops 125 bar short at the top")  # a falling scale
    assert "`from [245, 0] bar`" in d.hint
    (d,) = contract("input x in [0, 1] from [-1, 1] rad sensor swing.theta uses lv")
    assert d.message.endswith("it stops 1.4 rad short at the bottom and 1.4 rad short at the top")


@pytest.mark.parametrize("line", [
    "input x in [0, 1] from [0, 24.5] MPa sensor arm.p_head uses lv",
    "input x in [0, 1] from [0, 245] bar sensor arm.p_head uses lv",  # another unit
    "input x in [0, 1] from [24.5, 0] MPa sensor arm.p_head uses lv",  # falling
    "input x in [0, 1] from [-1, 30] MPa sensor arm.p_head uses lv",  # wider
    "input x in [0, 1] sensor bucket.fill uses lv",  # a fraction in [0, 1]: no scale needed
    "input x in [0, 1] from [0, 1] sensor bucket.fill uses lv",  # dimensionless, unitless
    'input x in [0, 1] from [0, 100] "%" sensor bucket.fill uses lv',
    'input x in [0, 1] from [0, 4000] "mm" sensor sonar.range uses lv',  # a unit as a string
    "input x in [0, 4] sensor sonar.range uses lv",  # the universe holds the range in SI
])
def test_scales_that_fit_their_signal(line):
    assert contract(line) == []


@pytest.mark.parametrize("line, code, message", [
    ("input x in [0, 1] from [0, 24.5] sensor arm.p_head uses lv", "unit-mismatch",
     "the scale of x has no unit (a plain number), but arm.p_head reports a pressure (Pa)"),
    ("input x in [0, 1] from [0, 90] deg sensor bucket.fill uses lv", "unit-mismatch",
     "the scale of x is in deg, an angle, but bucket.fill reports a fraction (1)"),
    ("input x in [0, 1] from [0, 1] MPa sensor tip.dz uses lv", "unknown-sensor",
     "machine lab has no sensor signal 'tip.dz'"),
])
def test_scale_and_signal_errors(line, code, message):
    (d,) = errors(contract(line))
    assert (d.code, d.message) == (code, message)


def test_a_channel_as_a_sensor_says_so():
    (d,) = errors(contract("input x in [0, 1] from [0, 1] MPa sensor tip.dz uses lv"))
    assert d.hint == "'tip.dz' is an actuation channel: an output drives it"


def test_an_output_may_have_a_scale_in_its_channels_dimension():
    line = "input x in [0, 1] from [0, 24.5] MPa sensor arm.p_head uses lv"
    tail = TAIL.replace("in [-1, 1] drives", "in [-1, 1] from [-3, 3] cm drives")
    assert contract(line, tail) == []
    (d,) = contract(line, TAIL.replace("in [-1, 1] drives", "in [-1, 1] from [-3, 3] drives"))
    assert (d.code, d.message) == ("channel-unit", "the scale of Δz has no unit (a plain "
                                   "number), but tip.dz takes a length (m)")


def test_units_are_checked_without_a_machine_and_on_outputs():
    text = ("ruleset r\nterms lv = uniform S M L\ninput x in [0, 1] from [0, 1] kpa uses lv\n"
            "output y in [-1, 1] from [0, 1] \"N  m\" default 0 uses lv\n"
            "block b { rule 1: if x is L then y is M }\n")
    found = errors(check(parse(text, "r.fz")))
    assert [(d.code, d.span.line, d.span.col, d.message, d.hint) for d in found] == [
        ("unknown-unit", 3, 31, "unknown unit 'kpa'", "did you mean 'kPa'?"),
        ("unknown-unit", 4, 33, "unknown unit 'N  m'", "did you mean 'N m'?"),
    ]


def test_every_problem_in_one_pass():
    text = (HEAD + "input x in [0, 1] from [0, 24.5] Mpa sensor arm.p_head uses lv\n"
            "input z in [0, 1] uses lv\n" + TAIL.replace("drives tip.dz", "drives tip.dzz")
            .replace("role tries = tries\n", "role tries = obstacle\n"))
    text = text.replace("x is S or x is M", "(x is S or x is M) and z is any")
    found = errors(check(parse(text, "r.fz")))
    assert [d.code for d in found] == ["unknown-unit", "unbound-input", "unknown-channel",
                                       "role-kind"]
    assert all(d.span.line > 0 for d in found)


# --- machines ---------------------------------------------------------------------------------


def test_the_machine_comes_from_the_file_or_the_caller():
    text = HEAD.replace("machine lab\n", "") + "input x in [0, 1] uses lv\n" + TAIL
    rs = parse(text, "r.fz")
    (d,) = errors(check(rs))  # bindings, no machine: an error at the first one
    assert (d.code, d.span.line, d.span.col) == ("no-machine", 4, 29)  # at `tip.dz`
    assert d.message.startswith("`drives tip.dz` needs a machine: add `machine ")
    assert [d.code for d in errors(check(rs, machine="lab"))] == ["unbound-input"]
    assert [d.code for d in errors(check(rs, machine=load_profile("20t")))] == ["unbound-input"]
    with pytest.raises(ValueError, match="known machines: 20t, lab"):
        check(rs, machine="moon")


def test_a_ruleset_without_bindings_needs_no_machine():
    text = "ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n" \
           "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }\nblock b { rule 1: if x is L then y is M }\n"
    assert errors(check(parse(text))) == []
    found = errors(check(parse(text), machine="lab"))
    assert [d.code for d in found] == ["unbound-role"] * 3 + ["unbound-input", "unbound-output"]
    assert {d.span.line for d in found if d.code == "unbound-role"} == {1}  # the header


def test_no_machine_suggests_the_machine_the_scales_fit():
    text = ("ruleset r\ninput x in [0, 1] from [0, 35] MPa sensor arm.p_head "
            "{ L = triangle(0, 1, 1) }\n")
    (d,) = errors(check(parse(text)))
    assert "add `machine 20t`" in d.message  # its relief is 35 MPa, the lab rig's 24.5


def test_machine_mismatch_and_unknown_machine():
    rs = parse(BOUND_TEXT.replace("machine lab", "machine 20t"), "r.fz")
    assert errors(check(rs)) == []
    (d,) = errors(check(rs, machine="lab"))
    assert (d.code, d.span.line, d.span.col) == ("machine-mismatch", 2, 1)
    rs = parse(BOUND_TEXT.replace("machine lab", "machine Lab"), "r.fz")
    (d,) = errors(check(rs))
    assert (d.code, d.span.col, d.hint) == ("unknown-machine", 9,
                                            "did you mean 'lab'? names are case-sensitive")
    assert errors(check(rs, machine="lab")) == [d]  # checked against lab all the same


def test_profiles_are_the_shipped_ones():
    assert profile_names() == ("20t", "lab")


# --- the loader and the CLI -------------------------------------------------------------------


def test_load_raises_contract_errors_not_warnings(tmp_path):
    f = tmp_path / "r.fz"
    f.write_text(BOUND_TEXT, encoding="utf-8")
    rs = load(f)
    assert rs.machine.name == "lab"
    assert rs.source_sha256 == hashlib.sha256(f.read_bytes()).hexdigest()
    assert digfuzz.load(f, machine="lab") == rs  # its warnings (narrow scales) do not raise
    with pytest.raises(SemanticError) as info:
        digfuzz.load(f, machine="20t")
    assert [d.code for d in info.value.diagnostics] == ["machine-mismatch"]
    f.write_text(BOUND_TEXT.replace(" sensor arm.p_head", "").replace(" drives tip.dz", ""),
                 encoding="utf-8")
    with pytest.raises(SemanticError) as info:
        load(f)
    assert [d.code for d in info.value.diagnostics] == ["unbound-input", "unbound-output"]
    assert "^" in info.value.render()


def test_an_included_library_may_not_bind(tmp_path):
    (tmp_path / "lib.fz").write_text("terms lv = uniform S M L\nrole give_up = x\n")
    f = tmp_path / "r.fz"
    f.write_text('ruleset r\ninclude "lib.fz"\n', encoding="utf-8")
    with pytest.raises(SemanticError) as info:
        load(f)
    assert info.value.first.code == "include-not-library"


def test_cli_check_with_a_machine(tmp_path, capsys):
    f = tmp_path / "r.fz"
    f.write_text(BOUND_TEXT, encoding="utf-8")
    assert main(["check", "--machine", "lab", str(f)]) == 0
    assert main(["check", "--machine", "20t", str(f)]) == 1
    assert "machine-mismatch" not in capsys.readouterr().err  # messages, not codes
    with pytest.raises(SystemExit) as info:
        main(["check", "--machine", "moon", str(f)])
    assert info.value.code == 2
    assert "unknown machine 'moon'; known machines: 20t, lab" in capsys.readouterr().err


# --- syntax and canonical form ----------------------------------------------------------------


def test_bindings_parse_with_their_spans():
    text = HEAD + "input x in [0, 1] from [0, 24.5] MPa sensor arm.p_head uses lv\n" + TAIL
    rs = parse(text, "r.fz")
    (x,), (y,) = rs.inputs, rs.outputs
    assert (x.sensor, x.sensor_span.line, x.sensor_span.col, x.sensor_span.end_col) == \
        ("arm.p_head", 4, 45, 55)
    assert (x.unit_span.col, x.unit_span.end_col) == (34, 37)
    assert (y.drives, y.drives_span.line, y.drives_span.col) == ("tip.dz", 5, 29)
    assert rs.machine == MachineDecl("lab") and (rs.machine.span.line, rs.machine.span.col) == (2, 1)
    role = rs.roles[0]
    assert (role.role, role.target, role.role_span.col, role.target_span.col) == \
        ("give_up", "return_to_start", 6, 16)


def test_the_formatter_puts_the_machine_under_the_header_and_keeps_comments():
    from digfuzz.dsl import format_source

    text = ("ruleset r  # head\n"
            "role tries = c  # the counter\n"
            "input x in [0, 1] from [0, 1] sensor  arm . p_head { L = triangle(0, 1, 1) }\n"
            "# for the lab rig\n"
            "machine  20t  # really\n"
            "counter c counts rule 1\n"
            "output y in [0, 1] from [0, 1] \"N m\" drives tip.dz default hold { M = triangle(0, 0.5, 1) }\n"
            "block b { rule 1: if x is L then y is M }\n")
    out = format_source(text)
    assert out == ("ruleset r  # head\n"
                   "# for the lab rig\n"
                   "machine 20t  # really\n\n"
                   "input x in [0, 1] from [0, 1] sensor arm.p_head { L = triangle(0, 1, 1) }\n\n"
                   "output y in [0, 1] from [0, 1] \"N m\" drives tip.dz default hold "
                   "{ M = triangle(0, 0.5, 1) }\n\n"
                   "counter c counts rule 1\n\n"
                   "role tries = c  # the counter\n\n"
                   "block b {\n  rule 1: if x is L then y is M\n}\n")
    assert parse(out) == parse(text) and format_source(out) == out


@pytest.mark.parametrize("text, expected", [
    ("ruleset r\nmachine\ninput x in [0, 1]\n", "expected a machine name such as lab"),
    ("ruleset r\ninput x in [0, 1] sensor arm uses l\n", "expected '.'"),
    ("ruleset r\nrole give_up return_to_start\n", "expected '='"),
    ("ruleset r\ninput x in [0, 1] uses l sensor arm.p_head\n",
     "unexpected keyword 'sensor': it binds an input, after its universe and scale"),
    ("ruleset r\noutput y in [0, 1] default 0 drives tip.dz\n",
     "unexpected keyword 'drives': it binds an output, after its universe and scale"),
    ("ruleset r\noutput y in [0, 1] sensor arm.p_head default 0\n", "it binds an input"),
])
def test_bindings_in_the_wrong_place_are_syntax_errors(text, expected):
    from digfuzz.errors import DslSyntaxError

    with pytest.raises(DslSyntaxError) as info:
        parse(text)
    assert expected in info.value.first.message


def test_new_keywords_are_no_names():
    from digfuzz.errors import DslSyntaxError

    for word in ("machine", "sensor", "drives", "role"):
        with pytest.raises(DslSyntaxError):
            parse(f"ruleset r\nfact {word}\n")
    assert parse("ruleset r\nmachine 20t\n").machine.name == "20t"
    assert parse("ruleset r\nfact machines\n").facts[0].name == "machines"

