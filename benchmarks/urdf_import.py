"""Group: `arm import`'s cost against the number of fixed links of a URDF (10 000, 20 000, 40 000).

The URDF is one revolute joint whose moved link carries n links on fixed joints, each with an inertial: the
import folds every one of them into the moved body. Its peer, measured on the same file in the same round,
is lxml parsing the file alone, the floor of any import. Each figure is the least of `rounds` rounds, each
round measuring every n in turn; the fitted exponent k of t ~ n^k says how the import grows (1: linear).
"""

import tempfile
import time
from pathlib import Path

from lxml import etree

from ilc_fmi.arm.urdf import arm_toml, read_chain

from .joints import exponent

SIZES = (10_000, 20_000, 40_000)
INERTIAL = ('<inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/>'
            '</inertial>')


def urdf_text(n):
    """A URDF of one revolute joint and n links fixed to the link it moves."""
    fixed = "".join(f'<link name="f{k}">{INERTIAL}</link><joint name="fj{k}" type="fixed"><parent link="moved"/>'
                    f'<child link="f{k}"/><origin xyz="0 0 0.001"/></joint>' for k in range(n))
    return (f'<robot name="fixed{n}"><link name="base"/><link name="moved">{INERTIAL}</link>{fixed}'
            '<joint name="j" type="revolute"><parent link="base"/><child link="moved"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>')


def _import(path):
    return arm_toml(read_chain(path), "arm")


def _parse(path):
    return etree.fromstring(Path(path).read_bytes())


def _seconds(function, path):
    started = time.perf_counter()
    function(path)
    return time.perf_counter() - started


def run(sizes=SIZES, rounds=3):
    """Print the table; return {n: (import seconds, parse seconds)}."""
    best = {n: [float("inf"), float("inf")] for n in sizes}
    with tempfile.TemporaryDirectory() as folder:
        paths = {}
        for n in sizes:
            paths[n] = Path(folder) / f"fixed{n}.urdf"
            paths[n].write_text(urdf_text(n), encoding="utf-8")
        for _ in range(rounds):
            for n in sizes:
                for k, function in enumerate((_import, _parse)):
                    best[n][k] = min(best[n][k], _seconds(function, paths[n]))
    first = sizes[0]
    print(f"## URDF import against the number of fixed links (least of {rounds} rounds)")
    print("| fixed links | import | per link | / first | lxml parse alone | import / parse |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        imported, parsed = best[n]
        print(f"| {n} | {imported:.2f} s | {imported / n * 1e6:.0f} µs | {imported / best[first][0]:.2f} "
              f"| {parsed:.3f} s | {imported / parsed:.0f} |")
    k = exponent(sizes, [best[n][0] for n in sizes])
    print(f"\nfitted exponent k, t ~ n^k: {k:.2f} (parse alone: {exponent(sizes, [best[n][1] for n in sizes]):.2f})\n")
    return {n: tuple(best[n]) for n in sizes}
