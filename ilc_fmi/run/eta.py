"""How long a run has left, as people read it ('40 s', '3 min 20 s', '1 h 05 min')."""


def duration_text(seconds):
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def time_left(elapsed, done, total):
    """The time the `total - done` parts to come take at the pace of the `done` parts in `elapsed` seconds."""
    return elapsed / done * (total - done) if done else float("nan")
