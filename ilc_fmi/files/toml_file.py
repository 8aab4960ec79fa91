"""TOML files from outside (scenario sources, sweep files, regression cases), read bounded and total; and the
quoting of every string and key in the TOML files ilc-fmi writes (`toml_string`, `toml_key`).

A file is read only when it is a regular file of at most `max_bytes`; it must be UTF-8 TOML whose
tables and arrays nest at most MAX_DEPTH deep and whose integers are TOML's, 64-bit (Python's parser reads
any size, and an integer of 400 digits is beyond a float wherever a number is used). Whatever is wrong
ends in one exception of the caller's class with a one-line message that names the file.
"""

import re

from .regular import read_regular_file

try:
    import tomllib
except ImportError:  # Python 3.10: the same parser, from PyPI
    import tomli as tomllib

# No ilc-fmi file nests deeper than a table of tables of a list; tomllib recurses once per level and
# runs out of stack some hundred levels down, so the bound is far above use and far below that.
MAX_DEPTH = 16
BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
# TOML's short escapes; every other character below U+0020, and DEL, is written as \uXXXX
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}
INTEGERS = range(-(2**63), 2**63)  # TOML's integers: 64-bit signed


def read_text(path, max_bytes, error):
    """The UTF-8 text of the regular file `path` (at most `max_bytes`); `error` (an exception class) with one
    line naming the file when it cannot be read or is not UTF-8."""
    try:
        return read_regular_file(path, max_bytes).decode("utf-8")
    except OSError as err:
        raise error(f"{path}: cannot read: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise error(f"{path}: not UTF-8 text ({err.reason} at byte {err.start})") from None


def read_toml(path, max_bytes, error):
    """The TOML file `path` as a dict; raise `error` (an exception class) with one line on any problem."""
    return parse_toml(read_text(path, max_bytes, error), path, error)


def parse_toml(text, path, error):
    """The TOML text (read from `path`, named in messages) as a dict; `error` with one line on any problem."""
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML: {err}") from None
    except RecursionError:
        raise error(f"{path}: nested more than {MAX_DEPTH} tables or arrays deep") from None
    except ValueError as err:  # an integer of more digits than Python converts
        raise error(f"{path}: not valid TOML: {str(err).partition(':')[0]}") from None
    if _depth(spec) > MAX_DEPTH:
        raise error(f"{path}: nested more than {MAX_DEPTH} tables or arrays deep")
    where = _big_integer(spec)
    if where is not None:
        raise error(f"{path}: {where}: an integer beyond TOML's 64-bit integers")
    return spec


def _big_integer(value):
    """The key (dotted, [k] for an array's item k from 1) of an integer in `value` beyond 64 bits, else None;
    without recursion."""
    stack = [(value, "")]
    while stack:
        item, where = stack.pop()
        if isinstance(item, dict):
            stack.extend((child, f"{where}.{key}" if where else str(key)) for key, child in item.items())
        elif isinstance(item, list):
            stack.extend((child, f"{where}[{k + 1}]") for k, child in enumerate(item))
        elif isinstance(item, int) and not isinstance(item, bool) and item not in INTEGERS:
            return where
    return None


def _depth(value):
    """How deep tables and arrays nest in `value` (a scalar: 0), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is None:
            continue
        deepest = max(deepest, level)
        if level <= MAX_DEPTH:
            stack.extend((child, level + 1) for child in children)
    return deepest


def toml_string(text):
    """`text` as a TOML basic string ("..."), whatever it holds: quotes, backslashes and control characters
    escaped, so that no text can end the string or start another line. ValueError for a lone surrogate,
    which no TOML file can hold."""
    quoted = []
    for c in text:
        if c in _ESCAPES:
            quoted.append(_ESCAPES[c])
        elif c < " " or c == "\x7f":
            quoted.append(f"\\u{ord(c):04X}")
        elif "\ud800" <= c <= "\udfff":
            raise ValueError(f"{text!r}: a lone surrogate cannot be written as TOML")
        else:
            quoted.append(c)
    return '"' + "".join(quoted) + '"'


def toml_key(name):
    """`name` as a TOML key: bare where TOML allows it (letters, digits, _ and -), else quoted."""
    return name if BARE_KEY.fullmatch(name) else toml_string(name)
