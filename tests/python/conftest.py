"""Shared fixtures of the Python binding's tests: where the apps and the
source tree are (set by tests/CMakeLists.txt), running an app, and the text
the apps write for a number."""
import math
import os
import subprocess

import pytest

SOURCE_DIR = os.environ.get(
    "WIREPOSE_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BIN_DIR = os.environ.get("WIREPOSE_BIN_DIR", os.path.join(SOURCE_DIR, "build", "bin"))
NOMINAL = os.path.join(SOURCE_DIR, "data", "layouts", "ic9254_nominal.json")
UWB = os.path.join(SOURCE_DIR, "data", "layouts", "uwb_planar_rbl.json")


def run_app(name, *args, check=True):
    """Runs build/bin/NAME with ARGS; returns the CompletedProcess (text)."""
    p = subprocess.run([os.path.join(BIN_DIR, name), *map(str, args)],
                       capture_output=True, text=True, timeout=300)
    if check and p.returncode != 0:
        raise AssertionError(f"{name} failed ({p.returncode}): {p.stderr.strip()}")
    return p


def g(v, digits):
    """A number as io/poses_csv.cc writes it: %.{digits}g, nan, inf, -inf."""
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return "%.*g" % (digits, v)


def csv_text(s):
    """A text field as the poses CSV writes it (',' -> ';', line breaks -> ' ')."""
    return s.replace(",", ";").replace("\n", " ").replace("\r", " ")


def write_readings_csv(path, ids, t, readings):
    """A readings CSV whose numbers read back exactly (repr is the shortest
    round trip); NaN as an empty field. Returns (t, readings) parsed back from
    the text, so a caller feeds Python the very values the app parses."""
    lines = ["t," + ",".join(ids)]
    for ti, row in zip(t, readings):
        lines.append(repr(float(ti)) + "," + ",".join(
            "" if math.isnan(v) else repr(float(v)) for v in row))
    text = "\n".join(lines) + "\n"
    with open(path, "w") as f:
        f.write(text)
    parsed_t, parsed = [], []
    for line in text.splitlines()[1:]:
        fields = line.split(",")
        parsed_t.append(float(fields[0]))
        parsed.append([float(x) if x else float("nan") for x in fields[1:]])
    return parsed_t, parsed


@pytest.fixture
def nominal():
    import wirepose
    return wirepose.load_layout(NOMINAL)
