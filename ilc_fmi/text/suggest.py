"""'Did you mean' for a mistyped name: the closest of the names there are (difflib's ratio)."""

import difflib


def did_you_mean(name, names):
    """'; did you mean A or B?' naming up to three of `names` closest to `name`, else ''. A name as
    `controller.gamma` is also matched without its first part (`gama` finds `controller.gamma`)."""
    by_key = {}
    for full in names:
        by_key.setdefault(full, full)
        if "." in full:
            by_key.setdefault(full.partition(".")[2], full)
    close = dict.fromkeys(by_key[key] for key in difflib.get_close_matches(name, list(by_key), n=3, cutoff=0.6))
    return f"; did you mean {' or '.join(close)}?" if close else ""
