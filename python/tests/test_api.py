"""The API's shape: docstrings on the functions themselves, one stub file with the types and no
second copy of the docs, trial()'s None defaults (the CLI's), and the mechanisms' joint names."""

import ast
import inspect
import pathlib
import re

import pytest

import losloc

STUB = pathlib.Path(losloc.__file__).with_name("__init__.pyi")
TABLE1_DESIRED = [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]


def public():
    return {name: getattr(losloc, name) for name in losloc.__all__ if name != "__version__"}


@pytest.mark.parametrize("name", sorted(set(losloc.__all__) - {"__version__"}))
def test_every_public_name_has_its_docstring_and_its_stub(name):
    obj = getattr(losloc, name)
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 40, f"{name}: no docstring for help()"
    stub = ast.parse(STUB.read_text())
    stubbed = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert name in stubbed, f"{name}: not in {STUB.name}"


def test_help_shows_the_signature_and_the_docs():
    assert str(inspect.signature(losloc.run)) == (
        "(experiment=None, *, trials=None, seed=None, threads=None, shard=None, output=None)")
    assert "FileNotFoundError" in losloc.run.__doc__ and "eta=0.02.toml" in losloc.run.__doc__
    assert "trial_defaults()" in losloc.trial.__doc__
    assert "joint_names" in losloc.Mechanism.__doc__
    assert "Cramér-Rao" in losloc.estimate.__doc__


def test_the_stub_holds_types_only():
    stub = ast.parse(STUB.read_text())
    for node in ast.walk(stub):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.Module)):
            assert ast.get_docstring(node) is None, f"{getattr(node, 'name', 'module')}: a docstring in the stub"


def test_trial_arguments_default_to_none_meaning_the_clis_defaults(cli):
    params = inspect.signature(losloc.trial).parameters
    defaults = losloc.trial_defaults()
    assert set(defaults) == set(params) - {"start", "desired"}
    assert all(params[name].default is None for name in defaults)
    # The same values as `losloc trial --help` names for its flags.
    help_text = cli("trial", "--help").stdout
    for name, value in defaults.items():
        if value is None:
            continue
        flag = re.search(rf"--{name.replace('_', '-')} <[A-Z_]+>\n(?:(?!\n      -).)*?\[default: ([^\]]+)\]",
                         help_text, re.S)
        assert flag, name
        cli_value = flag.group(1)
        assert (str(value) == cli_value if isinstance(value, str) else float(cli_value) == value), name
    # None means the default: all of them given explicitly change nothing.
    assert losloc.trial(desired=TABLE1_DESIRED) == losloc.trial(desired=TABLE1_DESIRED, **defaults)
    assert losloc.trial(desired=TABLE1_DESIRED, eta=None, sigma_um=None) == losloc.trial(desired=TABLE1_DESIRED)
    assert losloc.trial(desired=TABLE1_DESIRED, sigma_um=0.2) != losloc.trial(desired=TABLE1_DESIRED)


def test_joints_are_named_as_the_mechanism_names_them():
    assert losloc.Mechanism().joint_names == ("s1", "s2", "s3", "u1", "u2", "u3")
    assert losloc.Mechanism("6-UPS").joint_names == ("l1", "l2", "l3", "l4", "l5", "l6")
    # The readings file of a calibration (docs/calibration.md) names its joint columns q1..q6
    # whatever the mechanism: those columns' bindings and the stub's Campaign class may.
    columns = {"campaign.rs", "calibrate.rs"}
    sources = [pathlib.Path(losloc.__file__), STUB, *STUB.parents[1].glob("src/*.rs")]
    for path in sources:
        if path.name in columns:
            continue
        text = path.read_text()
        if path == STUB:
            stub = ast.parse(text)
            campaign = next(n for n in stub.body if getattr(n, "name", None) == "Campaign")
            text = text.replace(ast.get_source_segment(text, campaign), "")
        assert not re.search(r"\bq[1-6]\b", text), f"{path.name} names a joint q1..q6"
