"""Hostile and broken inputs: each must fail fast with a located ModelError.

Every payload that could execute code tries to create ``MARKER`` in the test's
temporary directory; the file must never appear.  Expression payloads are
tried directly with :func:`parse_expression` and inside a model file.
"""
import json
import os
import re
import time

import pytest
import sympy

import flatcli.loader as loader
import flatcli.yaml_source as yaml_source
from flatcli.loader import load_model
from flatcli.model import Location, ModelError
from flatcli.parser import parse_expression

TIME_LIMIT = 1.0       # seconds per input
# PyYAML's pure-Python scanner (only used when PyYAML lacks libyaml) reads about
# 1-2 MB/s, so a 1 MB file alone can take most of a second there.
PURE_PYTHON_TIME_LIMIT = 2.0

SYMBOLS = {n: sympy.Symbol(n, real=True) for n in ("x", "y", "u")}

# (id, template); "{marker}" is replaced by the path of the marker file.
EXPRESSIONS = [
    ("attribute", "x.real"),
    ("dunder_attribute", "x.__class__"),
    ("dunder_chain", "().__class__.__bases__[0].__subclasses__()"),
    ("import_call", "__import__('os').system('touch {marker}')"),
    ("import_double_quotes", '__import__("os").system("touch {marker}")'),
    ("lambda", "(lambda: 0)()"),
    ("lambda_payload", "(lambda: open(\"{marker}\", \"w\"))()"),
    ("list_comprehension", "[x for x in (1, 2)]"),
    ("dict_comprehension", "{x: 1 for x in (1, 2)}"),
    ("set_comprehension", "{x for x in (1, 2)}"),
    ("generator_expression", "sin(x for x in (1, 2))"),
    ("undeclared_function", "foo(x)"),
    ("globals", "globals()"),
    ("eval", "eval(\"open('{marker}', 'w')\")"),
    ("exec", 'exec("import os; os.system(\\"touch {marker}\\")")'),
    ("open_single_quotes", "open('{marker}', 'w')"),
    ("open_double_quotes", 'open("{marker}", "w")'),
    ("power_tower", "x**10**10**10"),
    ("numeric_power_tower", "9**9**9**9"),
    ("twos_tower", "2**2**2**2**2**2"),
    ("power_of_power", "(x**1000)**1000"),
    ("huge_integer_power", "(2**1000)**1000"),
    ("huge_literal", "9" * 5000),
    ("exp_of_log_tower", "exp(1000**3*log(10))"),
    ("e_power_of_log", "E**(1000**3*log(10))"),
    ("symbolic_exp_of_log", "exp(10**9*log(x))"),
    ("huge_product", "*".join(["10**999"] * 1000)),
    ("huge_sum_of_fractions", "+".join(f"1/{n}" for n in range(1000, 2400))),
    ("nested_parentheses", "(" * 100_000 + "x" + ")" * 100_000),
    ("nested_parentheses_101", "(" * 101 + "x" + ")" * 101),
    ("nested_unary_minus", "-" * 100_000 + "x"),
    ("nested_unary_minus_short", "-" * 9_000 + "x"),
    ("nested_calls", "sin(" * 99 + "x" + ")" * 99),
    ("long_sum", "x" + "+x" * 4_900),
    ("very_long", "x" + " " * 20_000),
    ("empty", ""),
    ("whitespace", "  \n\t  "),
    ("cyrillic_x", "\u0445 + 1"),
    ("cyrillic_only", "\u0445"),
    ("fullwidth_x", "\uff58"),
    ("fullwidth_digit", "x + \uff11"),
    ("ligature", "\ufb01"),
    ("bidi_override", "x\u202e + y"),
    ("subscript", "x[0]"),
    ("slice", "x[0:1]"),
    ("fstring", 'f"{x}"'),
    ("fstring_single", "f'{x}'"),
    ("string", '"abc"'),
    ("bytes", 'b"abc"'),
    ("walrus", "(y := 1)"),
    ("compare", "x < y"),
    ("boolop", "x and y"),
    ("not", "not x"),
    ("ifexp", "x if y else 0"),
    ("starred", "sin(*x)"),
    ("keyword", "sin(x=1)"),
    ("caret", "x^2"),
    ("floordiv", "x // 2"),
    ("matmul", "x @ y"),
    ("complex", "1j"),
    ("true", "True"),
    ("none", "None"),
    ("ellipsis", "..."),
    ("tuple", "x, y"),
    ("list", "[x, y]"),
    ("dict", "{1: x}"),
    ("null_byte", "x\x00"),
    ("statement", "x; import os"),
    ("import", "import os"),
    ("newline_statement", "x\nimport os"),
    ("yield", "(yield x)"),
    ("await", "await x"),
    ("apostrophe_derivative", "x'"),
    ("stray_apostrophe", "x + '"),
    ("function_as_name", "sin"),
    ("call_of_symbol", "x(1)"),
    ("call_of_call", "sin(x)(1)"),
    ("unbalanced", "sin(x"),
    ("division_by_zero", "1/0"),
    ("log_zero", "log(0)"),
    ("imaginary", "sqrt(-1)"),
    ("cube_root_of_negative", "(-8)**(1/3)"),
    ("infinite_float", "1e999"),
]


@pytest.fixture
def marker(tmp_path):
    path = tmp_path / "MARKER"
    yield path
    assert not path.exists(), "a payload created the marker file"


def timed(function, *args, limit=TIME_LIMIT, **kwargs):
    """Call ``function``; return the ModelError it raises, checking the time limit (CPU time of this
    process: what a hostile input could blow up, independent of the machine's load)."""
    start = time.process_time()
    with pytest.raises(ModelError) as info:
        function(*args, **kwargs)
    elapsed = time.process_time() - start
    assert elapsed < limit, f"took {elapsed:.2f} s"
    return info.value


def assert_located(error, path):
    message = str(error)
    assert re.match(re.escape(str(path)) + r":\d+:\d+: \S", message), message
    assert error.location is not None and error.location.line >= 1 and error.location.col >= 1


@pytest.mark.parametrize("template", [t for _, t in EXPRESSIONS], ids=[i for i, _ in EXPRESSIONS])
@pytest.mark.parametrize("derivatives", [False, True], ids=["plain", "implicit"])
def test_hostile_expression(template, derivatives, marker):
    text = template.replace("{marker}", str(marker))
    if derivatives and text == "x'":
        text = "u'"                               # u is not a base below
    error = timed(parse_expression, text, SYMBOLS, Location("m.yaml", 4, 6),
                  allow_derivatives=derivatives, bases={"x", "y"})
    assert_located(error, "m.yaml")


@pytest.mark.parametrize("template", [t for _, t in EXPRESSIONS], ids=[i for i, _ in EXPRESSIONS])
def test_hostile_expression_in_model_file(template, marker, tmp_path):
    text = template.replace("{marker}", str(marker))
    body = ("flatcli: 1\nname: m\nstates: [x, y]\ninputs: [u]\nequations:\n"
            f"  x: {json.dumps(text)}\n  y: u\n")
    path = tmp_path / "m.yaml"
    path.write_text(body)
    assert_located(timed(load_model, str(path)), path)


def _bomb():
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


MODEL_HEAD = "flatcli: 1\nname: m\nstates: [x]\ninputs: [u]\n"

# (id, content builder taking the marker path); str content is written as UTF-8.
FILES = [
    ("billion_laughs", lambda m: _bomb()),
    ("alias_in_model", lambda m: MODEL_HEAD + "equations: &e {x: u}\ndefinitions: *e\n"),
    ("merge_key", lambda m: MODEL_HEAD + "equations:\n  <<: {x: u}\n"),
    ("python_object_apply",
     lambda m: MODEL_HEAD + f'equations:\n  x: !!python/object/apply:os.system ["touch {m}"]\n'),
    ("python_object_apply_root", lambda m: f'!!python/object/apply:os.system ["touch {m}"]\n'),
    ("python_object_new",
     lambda m: MODEL_HEAD + f'equations:\n  x: !!python/object/new:os.system ["touch {m}"]\n'),
    ("python_name", lambda m: MODEL_HEAD + "equations:\n  x: !!python/name:os.system\n"),
    ("python_module", lambda m: MODEL_HEAD + "equations:\n  x: !!python/module:os\n"),
    ("python_tag_on_key", lambda m: MODEL_HEAD + f'? !!python/object/apply:os.system ["touch {m}"]'
                                                 "\n: 1\n"),
    ("custom_tag", lambda m: MODEL_HEAD + "equations: !foo {x: u}\n"),
    ("binary_tag", lambda m: MODEL_HEAD + "equations:\n  x: !!binary aGVsbG8=\n"),
    ("set_tag", lambda m: MODEL_HEAD + "equations: !!set {x}\n"),
    ("binary_file", lambda m: bytes(range(256)) * 64),
    ("non_utf8", lambda m: b"flatcli: 1\nname: m\ndescription: caf\xe9\n"),
    ("utf16", lambda m: MODEL_HEAD.encode("utf-16")),
    ("huge_file", lambda m: b"# " + b"x" * (2 * 1024 * 1024) + b"\n"),
    ("huge_expression", lambda m: MODEL_HEAD + "equations:\n  x: " + "u+" * 400_000 + "u\n"),
    ("many_expressions", lambda m: MODEL_HEAD + "equations: {x: u}\ndefinitions:\n" + "".join(
        f"  d{i}: " + "+".join(["sin(x*u)"] * 1000) + "\n" for i in range(80))),
    ("many_nodes", lambda m: MODEL_HEAD + "sweep: {k: [" + "1, " * 300_000 + "1]}\n"),
    ("deep_nesting", lambda m: MODEL_HEAD + "x: " + "[" * 100_000 + "]" * 100_000 + "\n"),
    ("deep_mappings", lambda m: MODEL_HEAD + "x: " + "{a: " * 10_000 + "1" + "}" * 10_000 + "\n"),
    ("list_document", lambda m: "- flatcli: 1\n- name: m\n"),
    ("scalar_document", lambda m: "hello\n"),
    ("empty_file", lambda m: ""),
    ("only_comments", lambda m: "# nothing here\n"),
    ("two_documents", lambda m: MODEL_HEAD + "---\n" + MODEL_HEAD),
    ("duplicate_keys", lambda m: MODEL_HEAD + "equations: {x: u}\nequations: {x: u}\n"),
    ("duplicate_nested_keys", lambda m: MODEL_HEAD + "equations: {x: u, x: u}\n"),
    ("null_byte", lambda m: MODEL_HEAD + "equations: {x: u}\x00\n"),
    ("control_character", lambda m: MODEL_HEAD + "description: \x1b[31mred\n"),
    ("yaml_syntax", lambda m: MODEL_HEAD + "equations: {x: [u\n"),
    ("tab_indentation", lambda m: MODEL_HEAD + "equations:\n\tx: u\n"),
    ("dunder_state_name", lambda m: "flatcli: 1\nname: m\nstates: [__import__]\ninputs: [u]\n"
                                    "equations: {__import__: u}\n"),
    ("expression_as_key", lambda m: MODEL_HEAD + "equations: {\"x.__class__\": u, x: u}\n"),
    ("mapping_as_name", lambda m: MODEL_HEAD.replace("name: m", "name: {a: b}")
     + "equations: {x: u}\n"),
    ("boolean_version", lambda m: MODEL_HEAD.replace("flatcli: 1", "flatcli: true")
     + "equations: {x: u}\n"),
    ("complex_key", lambda m: MODEL_HEAD + "? [a, b]\n: 1\n"),
    ("nan_parameter", lambda m: MODEL_HEAD + "parameters: {k: .nan}\nequations: {x: u}\n"),
    ("inf_parameter", lambda m: MODEL_HEAD + "parameters: {k: .inf}\nequations: {x: u}\n"),
]


def _write(path, content):
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")


@pytest.fixture(params=["libyaml", "python"])
def yaml_backend(request, monkeypatch):
    """Run file payloads with the libyaml event parser and with the pure-Python one."""
    if request.param == "python":
        monkeypatch.setattr(yaml_source, "StrictLoader", yaml_source.PyStrictLoader)
    elif yaml_source.CParser is None:
        pytest.skip("PyYAML without libyaml")
    return request.param


@pytest.mark.parametrize("build", [b for _, b in FILES], ids=[i for i, _ in FILES])
def test_hostile_file(build, marker, tmp_path, yaml_backend):
    path = tmp_path / "m.yaml"
    _write(path, build(marker))
    limit = TIME_LIMIT if yaml_backend == "libyaml" else PURE_PYTHON_TIME_LIMIT
    assert_located(timed(load_model, str(path), limit=limit), path)


def test_billion_laughs_message(tmp_path, marker):
    path = tmp_path / "m.yaml"
    path.write_text(_bomb())
    error = timed(load_model, str(path))
    assert str(error) == f"{path}:1:5: YAML aliases are not allowed (found anchor &a0)"


def test_python_tag_message(tmp_path, marker):
    path = tmp_path / "m.yaml"
    path.write_text(MODEL_HEAD + "equations:\n"
                    f'  x: !!python/object/apply:os.system ["touch {marker}"]\n')
    error = timed(load_model, str(path))
    assert str(error) == f"{path}:6:6: unsupported YAML tag '!!python/object/apply:os.system'"


def test_huge_file_message(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_bytes(b"#" * (loader.MAX_FILE_SIZE + 1))
    assert str(timed(load_model, str(path))) == (
        f"{path}:1:1: file too large (limit {loader.MAX_FILE_SIZE} bytes)")


def test_non_utf8_location(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_bytes(b"flatcli: 1\nname: m\ndescription: caf\xe9\n")
    assert str(timed(load_model, str(path))) == f"{path}:3:17: file is not valid UTF-8 text"


def test_duplicate_key_message(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(MODEL_HEAD + "equations: {x: u}\nequations: {x: u}\n")
    assert str(timed(load_model, str(path))) == (
        f"{path}:6:1: duplicate key 'equations' (first at line 5)")


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_endless_device(tmp_path):
    link = tmp_path / "zero.yaml"
    link.symlink_to("/dev/zero")
    assert_located(timed(load_model, str(link)), link)


def test_directory_as_model(tmp_path):
    assert_located(timed(load_model, str(tmp_path)), tmp_path)


def test_there_are_enough_hostile_inputs():
    assert len(EXPRESSIONS) + len(FILES) >= 30


# -- fuzzing --------------------------------------------------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_PIECES = st.sampled_from(["x", "y", "u", "'", "''", "(", ")", "[", "]", "+", "-", "*", "/",
                           "**", "^", ".", ",", " ", "1", "0", "2.5", "1e3", "sin", "atan2",
                           "pi", "E", "_", "__class__", "lambda", ":", "=", "\"", "\n",
                           "\u0445", "for", "in", "if", "else", "10**10", "j", "@", "!"])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pieces=st.lists(_PIECES, max_size=30), derivatives=st.booleans())
def test_fuzz_expressions_raise_only_model_errors(pieces, derivatives):
    text = "".join(pieces)
    start = time.process_time()
    try:
        result = parse_expression(text, SYMBOLS, Location("m.yaml", 1, 1),
                                  allow_derivatives=derivatives, bases={"x", "y"})
    except ModelError as error:
        assert_located(error, "m.yaml")
    else:
        assert isinstance(result, sympy.Basic)
    assert time.process_time() - start < TIME_LIMIT


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.one_of(st.binary(max_size=300),
                      st.text(max_size=300).map(str.encode),
                      st.lists(st.sampled_from(["flatcli: 1\n", "name: m\n", "states: [x]\n",
                                                "inputs: [u]\n", "equations: {x: u}\n", "- ",
                                                "  ", "&a ", "*a", "!!str ", "{", "}", "[",
                                                "]", ": ", "x'", "'", "\"", "#", "\n", "?"]),
                               max_size=40).map(lambda parts: "".join(parts).encode())))
def test_fuzz_files_raise_only_model_errors(data):
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "m.yaml")
        with open(path, "wb") as handle:
            handle.write(data)
        start = time.process_time()
        try:
            load_model(path)
        except ModelError as error:
            assert_located(error, path)
        assert time.process_time() - start < TIME_LIMIT


@pytest.mark.parametrize("key", ["\n", "a\rb", "x\ty", "\x00"])
def test_a_name_with_control_characters_stays_on_one_line(tmp_path, key):
    # found by the property test: a key or name quoted in the message used to break it over lines
    path = tmp_path / "m.yaml"
    path.write_text("flatcli: 1\nname: m\nstates: [x]\ninputs: [u]\nequations:\n  x: u\nexpect:\n  flat: true\n"
                    f"  {json.dumps(key)}: 1\n")
    with pytest.raises(ModelError) as info:
        load_model(str(path))
    text = str(info.value)
    assert "\n" not in text and "\r" not in text and "\x00" not in text, repr(text)
    assert text.startswith(f"{path}:9:") and "unknown key" in text
