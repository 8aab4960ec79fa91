"""Text that reaches a terminal: control characters escaped, error lines and lists of names bounded.

Names and titles come from files made elsewhere; printed raw, an escape sequence in one (ESC, or the C1
CSI/OSC characters) moves the cursor or sets the terminal's title. So every control character (C0, DEL,
C1) is printed as its \\x escape; printable unicode stays as it is. A list of 400 000 names, or a huge
value, would make an error line of megabytes: lines and lists are cut, saying how much was left out.
"""

MAX_LINE = 2000  # characters of one error line
MAX_NAMES = 10  # names of a list in a message

_CONTROLS = [*range(0x20), 0x7F, *range(0x80, 0xA0)]
_ESCAPES = {code: f"\\x{code:02x}" for code in _CONTROLS}
_ESCAPES_BUT_LINES = {code: text for code, text in _ESCAPES.items() if chr(code) not in "\n\t"}


def escaped(text, lines=False):
    """`text` with its control characters as \\x escapes (`lines`: newlines and tabs stay)."""
    return str(text).translate(_ESCAPES_BUT_LINES if lines else _ESCAPES)


def names(items, limit=MAX_NAMES):
    """`items` joined by commas, the first `limit` of them and how many more there are."""
    items = list(items)
    shown = ", ".join(str(item) for item in items[:limit])
    return shown + (f" ... and {len(items) - limit} more" if len(items) > limit else "")


def one_line(text, limit=MAX_LINE):
    """`text` as one line of at most about `limit` characters: whitespace runs become one space, control
    characters are escaped, and a longer line is cut, saying how many characters were left out."""
    line = escaped(" ".join(str(text).split()))
    if len(line) <= limit:
        return line
    return f"{line[:limit]} ... and {len(line) - limit} more characters"


class EscapingStream:
    """A text stream that writes to `stream` with control characters escaped, newlines and tabs kept."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text):
        return self.stream.write(escaped(text, lines=True))

    def __getattr__(self, name):  # flush, isatty, fileno, encoding, ...: the stream's own
        return getattr(self.stream, name)
