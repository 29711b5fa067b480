"""How an experiment argument is read: a path (str or os.PathLike), TOML text, or a dict.

The rule: an os.PathLike is always a path; a str naming an existing file is a path; any other str
with a newline or not ending in `.toml` is TOML text, and one ending in `.toml` is a missing file
(FileNotFoundError). Sweep folders name their files `eta=0.02.toml`, so `=` says nothing.
"""

import pathlib

import pytest

import losloc

TEXT = 'name = "{name}"\ntrials = 10\n'


@pytest.fixture
def runs(tmp_path, monkeypatch):
    """A sweep folder `runs/` holding `eta=0.02.toml` (named `from-file`), the cwd its parent."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "eta=0.02.toml").write_text(TEXT.format(name="from-file"))
    return tmp_path / "runs"


def test_a_path_with_an_equals_sign_is_a_path(runs):
    for given in ("runs/eta=0.02.toml", pathlib.Path("runs/eta=0.02.toml"), runs / "eta=0.02.toml",
                  str(runs / "eta=0.02.toml")):
        assert losloc.resolve(given)["name"] == "from-file", given
    assert losloc.run("runs/eta=0.02.toml")["trials"] == 10


def test_a_str_naming_an_existing_file_is_a_path_whatever_its_ending(runs):
    (runs / "notes.txt").write_text(TEXT.format(name="from-txt"))
    assert losloc.resolve("runs/notes.txt")["name"] == "from-txt"
    assert losloc.resolve(pathlib.Path("runs/notes.txt"))["name"] == "from-txt"


@pytest.mark.parametrize("given", [
    "runs/eta=0.05.toml",
    pathlib.Path("runs/eta=0.05.toml"),
    pathlib.Path("runs/eta=0.05"),  # a PathLike is a path, ending or not
    "missing/experiment.toml",
])
def test_a_missing_path_is_a_file_not_found_error_naming_it(runs, given):
    with pytest.raises(FileNotFoundError) as err:
        losloc.run(given)
    assert err.value.filename == str(given)
    assert str(given) in str(err.value)
    with pytest.raises(FileNotFoundError):
        losloc.trials(given)
    with pytest.raises(FileNotFoundError):
        losloc.resolve(given)


def test_a_str_with_a_newline_is_toml_text_even_ending_in_toml(runs):
    text = TEXT.format(name="from-text") + "# like runs/eta=0.02.toml"
    assert losloc.resolve(text)["name"] == "from-text"
    assert losloc.resolve(text + "\n")["name"] == "from-text"


def test_a_one_line_str_not_ending_in_toml_is_toml_text(runs):
    assert losloc.resolve('name = "one-line"')["name"] == "one-line"
    assert losloc.resolve('name = "ends-in.toml"')["name"] == "ends-in.toml"
    # Not a file and not TOML either: the TOML parser's message, naming the string.
    with pytest.raises(ValueError, match=r"^<string>: invalid TOML"):
        losloc.resolve("runs/eta=0.02.tom")


def test_a_directory_is_an_os_error_naming_it(runs):
    with pytest.raises(IsADirectoryError) as err:
        losloc.resolve(runs)
    assert err.value.filename == str(runs)


def test_a_bad_file_is_a_value_error_naming_the_file(runs):
    (runs / "eta=bad.toml").write_text('name = "x"\n[actuation]\neta = "big"\n')
    with pytest.raises(ValueError, match=r"^runs/eta=bad\.toml: actuation\.eta: .*line 3"):
        losloc.run("runs/eta=bad.toml")
