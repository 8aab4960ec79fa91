"""The C FMUs never crash their host: random FMI call sequences (tests/hosts/fuzz_fmi2.c, fuzz_fmi3.c) against
each FMU's own sources/, built with AddressSanitizer and UndefinedBehaviorSanitizer (leaks included).

Any function in any mode, random value references, counts and values, NULL arguments, strings holding
printf conversions, FMU states set, serialized, corrupted and deserialized: every call must return, and the
sequences must reach the deep paths (initialized instances, successful steps and restored states), or the
test would pass without testing them."""

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

HOSTS = Path(__file__).resolve().parent / "hosts"
SANITIZERS = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


@pytest.fixture(scope="module")
def sanitizing_cc(tmp_path_factory):
    """gcc, if it builds and runs a program with the sanitizers here."""
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("gcc not installed")
    folder = tmp_path_factory.mktemp("sanitizer_probe")
    (folder / "probe.c").write_text("#include <stdlib.h>\nint main(void) { free(malloc(8)); return 0; }\n")
    built = subprocess.run([cc, *SANITIZERS, "probe.c", "-o", "probe"], cwd=folder, capture_output=True)
    if built.returncode != 0 or subprocess.run([str(folder / "probe")], capture_output=True).returncode != 0:
        pytest.skip("gcc cannot build and run programs with AddressSanitizer here")
    return cc


def build_fuzzer(cc, fmu, driver, folder):
    with zipfile.ZipFile(fmu) as archive:
        for name in archive.namelist():
            if name.startswith("sources/") and name.endswith((".c", ".h")):
                (folder / Path(name).name).write_bytes(archive.read(name))
    sources = sorted(p.name for p in folder.glob("*.c"))
    shutil.copy(HOSTS / driver, folder / driver)
    command = [cc, "-std=c99", "-g", "-O1", *SANITIZERS, "-Wall", "-Wextra", "-I.", *sources, driver, "-lm",
               "-o", "fuzz"]
    built = subprocess.run(command, cwd=folder, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    return folder / "fuzz"


def run_fuzzer(program, sequences, seed, *args):
    result = subprocess.run([str(program), str(sequences), str(seed), *map(str, args)], capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "Sanitizer" not in result.stderr, result.stderr[-4000:]
    words = result.stdout.split()
    return {words[i]: int(words[i + 1]) for i in range(0, len(words), 2)}


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
def test_random_call_sequences_on_the_plant_stay_memory_safe(sanitizing_cc, plant_fmu, plant_fmu3, tmp_path, edition):
    fmu, driver = (plant_fmu, "fuzz_fmi2.c") if edition == "2.0" else (plant_fmu3, "fuzz_fmi3.c")
    counts = run_fuzzer(build_fuzzer(sanitizing_cc, fmu, driver, tmp_path), 20_000, 1)
    assert counts["sequences"] == 20_000
    assert counts["initialized"] > 10_000 and counts["steps"] > 500 and counts["restored"] > 1_000, counts


def test_random_call_sequences_on_the_native_controller_stay_memory_safe(sanitizing_cc, native_controller_fmu,
                                                                         controller_reference, tmp_path):
    counts = run_fuzzer(build_fuzzer(sanitizing_cc, native_controller_fmu, "fuzz_fmi2.c", tmp_path), 2_000, 1,
                        controller_reference)
    assert counts["initialized"] > 500 and counts["steps"] > 50, counts
