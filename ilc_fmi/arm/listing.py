"""What `ilc-fmi arms` and `ilc-fmi arm show` print: the arms one can name, and one arm's tables."""

import numpy as np

from ..files.toml_file import parse_toml
from ..text.console_table import table_text
from ..text.printed import escaped
from .catalog import LOCAL_DIR, arm_files, load_arm
from .description import ArmError


def arms_text():
    """One line per arm: name, joints, where it is (shipped or its file), the source of its kinematics; a file in
    ./arms/ that is no valid arm says why instead."""
    rows = []
    for name, path in arm_files():
        where = str(path) if path.parent == LOCAL_DIR else "shipped"
        try:
            arm = load_arm(path)
        except (ArmError, OSError) as err:
            rows.append((name, "-", where, f"not usable: {err}"))
            continue
        rows.append((name, str(arm.n), where, arm.block_sources["kinematics"]))
    return table_text(("name", "joints", "where", "source (kinematics)"), rows)


def _deg(value):
    return "-" if not np.isfinite(value) else f"{np.degrees(value):g}"


def _geometry(arm, raw):
    """The joint's geometry as the file gives it."""
    if arm.convention == "urdf":
        return [" ".join(f"{v:g}" for v in raw.get(key, default)) for key, default in
                (("xyz", [0, 0, 0]), ("rpy", [0, 0, 0]), ("axis", [1, 0, 0]))]
    return [f"{raw['a']:g}", f"{raw['alpha_deg']:g}", f"{raw['d']:g}", f"{raw.get('theta_offset_deg', 0.0):g}"]


def arm_text(arm):
    """The joint table (geometry as in the file, limits, drive data), the tool point and the inertial sets of
    `arm`, as its file gives them; the file's free text with its control characters escaped."""
    raw = parse_toml(arm.data.decode(), arm.path, ArmError)
    geometry = (["xyz (m)", "rpy (rad)", "axis"] if arm.convention == "urdf"
                else ["a (m)", "alpha (deg)", "d (m)", "theta offset (deg)"])
    headers = ["joint", "name", *geometry, "home (deg)", "q min (deg)", "q max (deg)", "qd max (deg/s)",
               "tau max (N.m)", "armature (kg.m2)", "damping (N.m.s/rad)", "coulomb (N.m)"]
    rows = []
    for i, joint in enumerate(arm.joints):
        rows.append((str(i + 1), joint.name, *_geometry(arm, raw["joints"][i]), _deg(arm.home[i]),
                     _deg(arm.q_min[i]), _deg(arm.q_max[i]), _deg(arm.qd_max[i]), f"{arm.tau_max[i]:g}",
                     f"{arm.armature[i]:g}", f"{arm.damping[i]:g}", f"{arm.coulomb[i]:g}"))
    lines = [f"{arm.name}: {escaped(arm.title)}, {arm.n} joints, {arm.convention} ({escaped(arm.path)})",
             f"gravity {arm.gravity:g} m/s2 along -z of the base", "",
             table_text(headers, rows), "",
             "tool point in the last link's frame: (" + ", ".join(f"{v:g}" for v in raw["tool"]["xyz"]) + ") m",
             ""]
    lines += [f"source, {block}: {escaped(text)}" for block, text in arm.block_sources.items()]
    for k, name in enumerate(arm.inertial_sets):
        entry = raw["inertial_sets"][name]
        lines += ["", f"inertial set {escaped(name)}" + (" (the default)" if k == 0 else "")
                  + f": {escaped(entry['source'])}", f"frame: {escaped(entry.get('frame', '-'))}"]
        link_rows = [(str(i + 1), f"{link['mass']:g}", " ".join(f"{v:g}" for v in link["com"]),
                      " ".join(f"{v:g}" for v in link["inertia"])) for i, link in enumerate(entry["links"])]
        lines.append(table_text(("link", "mass (kg)", "com (m)", "inertia xx yy zz xy xz yz (kg.m2)"), link_rows))
    return "\n".join(lines)
