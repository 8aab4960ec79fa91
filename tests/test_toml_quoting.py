"""The quoting of every string and key in the TOML files ilc-fmi writes: whatever the text, it reads back as it was
and adds nothing to the file."""

import pytest

from ilc_fmi.files.toml_file import parse_toml, toml_key, toml_string

TEXTS = ["plain", "", 'x"\n[controller]\nlaw = "venv.__main__:X"\nswallow = """', "'''", '"""', "back\\slash\\",
         "tab\tcr\rff\fbs\b", "".join(chr(c) for c in range(32)) + "\x7f", "é ü 漢字 🙂 \u2028", "# not a comment",
         "nominal.mass", "a = 1"]


@pytest.mark.parametrize("text", TEXTS)
def test_a_string_and_a_key_read_back_as_they_were(text):
    spec = parse_toml(f"value = {toml_string(text)}\n{toml_key(text)} = 1\n", "written.toml", ValueError)
    assert spec == {"value": text, text: 1}
    assert "\n" not in toml_string(text) and "\n" not in toml_key(text)


def test_a_dotted_name_is_one_key_not_a_table():
    assert parse_toml(f"{toml_key('nominal.mass')} = 2\n", "written.toml", ValueError) == {"nominal.mass": 2}


def test_a_lone_surrogate_is_refused():
    with pytest.raises(ValueError, match="lone surrogate"):
        toml_string("a\ud800")
