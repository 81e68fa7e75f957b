#!/usr/bin/env python3
"""Load flapdyn CSV outputs as users do and compare with the JSON of the
same run (tests/cli/test_loading.sh, issue 16: one CSV dialect).

usage: load_check.py OCTAVE DIR NAME...
  DIR/NAME.csv and DIR/NAME.json: one script's --csv and --json output.

For each NAME, with Python's json as the reference (a parser that is not
flapdyn's):
  - numpy.genfromtxt(names=True): the field names are the JSON columns (the
    header line is first), one record per JSON row, numeric columns equal to
    the JSON numbers bit for bit;
  - numpy.loadtxt (dtype=str, quotechar): every cell; as float on the
    numeric columns, equal to the JSON numbers;
  - Python's csv module: the header, the '# units:' line (the units of the
    JSON), every cell against the JSON value (strings quoted, so a string
    "1" stays the string "1"), every number in the shortest text that reads
    back as the same double (Python's repr is shortest round trip);
  - Octave's dlmread and csvread (one octave-cli for all files): numeric
    columns equal to the JSON numbers, written back through fwrite.
Prints one line per failure and "load_check: N passed, N failed".
"""
import csv
import json
import math
import os
import re
import struct
import subprocess
import sys

import numpy as np

PASS = 0
FAIL = 0


def ok(cond, what):
    global PASS, FAIL
    if cond:
        PASS += 1
    else:
        FAIL += 1
        print("FAIL: " + what)


def digits(text):
    """significant digits of a decimal number's text"""
    m = re.match(r"^[-+]?(\d*)\.?(\d*)(?:[eE][-+]?\d+)?$", text)
    if not m:
        return None
    return (m.group(1) + m.group(2)).lstrip("0").rstrip("0")


def same(a, b):
    return (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)) or a == b


def json_number(v):
    """a JSON cell as the float a CSV loader should give (null: NaN/inf)"""
    if v is None:
        return None
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return float(v)
    return None


def check(d, name):
    csvp, jsonp = os.path.join(d, name + ".csv"), os.path.join(d, name + ".json")
    with open(jsonp, encoding="utf-8") as f:
        doc = json.load(f)
    cols, rows = doc["columns"], doc["rows"]
    units = doc.get("units") or [""] * len(cols)
    ncol = len(cols)
    ok(all(len(r) == ncol for r in rows), "%s: json rows of %d cells" % (name, ncol))
    # numeric columns: every JSON cell a number (null allowed: NaN/inf)
    numeric = [j for j in range(ncol)
               if all(r[j] is None or (isinstance(r[j], (int, float)) and not isinstance(r[j], bool))
                      for r in rows)
               and any(r[j] is not None for r in rows)]
    with open(csvp, encoding="utf-8", newline="") as f:
        text = f.read()
    lines = text.split("\n")
    ok(text.endswith("\n"), "%s: csv ends in a newline" % name)
    # --- Python's csv module
    recs = list(csv.reader(lines[:-1]))
    ok(recs[0] == cols, "%s: csv header %r == json columns %r" % (name, recs[0], cols))
    k = 1
    comments = []
    while k < len(lines) - 1 and lines[k].startswith("#"):
        comments.append(lines[k])
        k += 1
    want_units = " ".join("%s=%s" % (c, u) for c, u in zip(cols, units) if u)
    if want_units:
        ok(comments[:1] == ["# units: " + want_units],
           "%s: second line %r is '# units: %s'" % (name, comments[:1], want_units))
    else:
        ok(not any(c.startswith("# units:") for c in comments), "%s: no units line without units" % name)
    data = recs[k:]
    ok(len(data) == len(rows), "%s: csv module reads %d rows, json %d" % (name, len(data), len(rows)))
    ok(not any(l.startswith("#") for l in lines[k:]), "%s: no comment among the rows" % name)
    bad = []
    for i, (rec, row) in enumerate(zip(data, rows)):
        raw = lines[k + i]
        if len(rec) != ncol:
            bad.append("row %d has %d cells" % (i + 1, len(rec)))
            continue
        for j, (cell, v) in enumerate(zip(rec, row)):
            if isinstance(v, str):
                q = '"' + v.replace('"', '""') + '"'
                if q not in raw or cell != v:
                    bad.append("row %d col %s: string %r not quoted as %s" % (i + 1, cols[j], v, q))
            elif isinstance(v, bool):
                if cell != ("true" if v else "false"):
                    bad.append("row %d col %s: %r for %r" % (i + 1, cols[j], cell, v))
            elif v is None:
                if cell not in ("", "nan", "inf", "-inf"):
                    bad.append("row %d col %s: %r for null" % (i + 1, cols[j], cell))
            else:
                x = float(cell)
                if x != float(v):
                    bad.append("row %d col %s: %r != json %r" % (i + 1, cols[j], cell, v))
                elif digits(cell) != digits(repr(float(v)).replace("inf", "")):
                    bad.append("row %d col %s: %r is not the shortest round trip (%r)"
                               % (i + 1, cols[j], cell, repr(float(v))))
                elif isinstance(v, float) and re.match(r"^-?\d+$", cell):
                    bad.append("row %d col %s: float %r written without '.' or exponent" % (i + 1, cols[j], cell))
    ok(not bad, "%s: csv module cells: %s" % (name, "; ".join(bad[:5])))
    info = {"name": name, "skip": 1 + len(comments), "numeric": numeric, "rows": rows, "ncol": ncol,
            "cols": cols, "octave": not name.startswith("q_")}
    if name.startswith("q_"):
        # strings holding ',', '"' or '#': genfromtxt and Octave do not read
        # quotes (flapdyn(1) OUTPUT says so); loadtxt with quotechar does
        ok([list(r) for r in np.loadtxt(csvp, delimiter=",", skiprows=1, dtype=str, quotechar='"',
                                         ndmin=2)] == data, "%s: loadtxt(quotechar) cells" % name)
        return info
    # --- numpy.genfromtxt(names=True)
    g = np.genfromtxt(csvp, delimiter=",", names=True, dtype=None, encoding="utf-8")
    g = np.atleast_1d(g)
    ok(list(g.dtype.names) == cols, "%s: genfromtxt names %r == %r" % (name, g.dtype.names, cols))
    ok(len(g) == len(rows), "%s: genfromtxt %d records, json %d" % (name, len(g), len(rows)))
    gf = np.atleast_1d(np.genfromtxt(csvp, delimiter=",", names=True, usecols=numeric))
    bad = [(cols[j], i + 1) for j in numeric for i, r in enumerate(rows)
           if r[j] is not None and float(gf[cols[j]][i]) != float(r[j])]
    ok(not bad, "%s: genfromtxt numbers differ from json at %r" % (name, bad[:5]))
    # --- numpy.loadtxt: all cells as text, numeric columns as floats
    lt = np.loadtxt(csvp, delimiter=",", skiprows=1, dtype=str, quotechar='"', ndmin=2)
    ok(lt.shape == (len(rows), ncol) or (len(rows) == 0),
       "%s: loadtxt shape %r, expected %r" % (name, lt.shape, (len(rows), ncol)))
    ok([list(r) for r in lt] == data, "%s: loadtxt cells equal the csv module's" % name)
    if numeric and rows:
        ln = np.loadtxt(csvp, delimiter=",", skiprows=1, usecols=numeric, ndmin=2)
        bad = [(cols[j], i + 1) for c, j in enumerate(numeric) for i, r in enumerate(rows)
               if r[j] is not None and float(ln[i, c]) != float(r[j])]
        ok(not bad, "%s: loadtxt numbers differ from json at %r" % (name, bad[:5]))
    return info


def octave(oct_bin, d, infos):
    lines = []
    for inf in infos:
        if not inf["rows"] or not inf["octave"]:
            continue
        p = os.path.join(d, inf["name"])
        for fn, call in (("dlmread", 'dlmread("%s.csv", ",", %d, 0)'),
                         ("csvread", 'csvread("%s.csv", %d, 0)')):
            lines.append('x = %s; f = fopen("%s.%s.bin", "w"); fwrite(f, size(x), "double"); '
                         'fwrite(f, x, "double"); fclose(f);'
                         % (call % (p, inf["skip"]), p, fn))
    script = os.path.join(d, "load.m")
    with open(script, "w") as f:
        f.write("\n".join(lines) + "\n")
    r = subprocess.run([oct_bin, "-q", "--no-gui", "--norc", script], capture_output=True, text=True)
    ok(r.returncode == 0, "octave-cli failed (%d): %s" % (r.returncode, r.stderr[-500:]))
    for inf in infos:
        if not inf["rows"] or not inf["octave"]:
            continue
        for fn in ("dlmread", "csvread"):
            p = os.path.join(d, "%s.%s.bin" % (inf["name"], fn))
            if not os.path.exists(p):
                ok(False, "%s: octave %s wrote nothing" % (inf["name"], fn))
                continue
            with open(p, "rb") as f:
                b = f.read()
            m, n = struct.unpack("<2d", b[:16])
            m, n = int(m), int(n)
            vals = struct.unpack("<%dd" % (m * n), b[16:])
            ok((m, n) == (len(inf["rows"]), inf["ncol"]),
               "%s: octave %s size %dx%d, expected %dx%d" % (inf["name"], fn, m, n, len(inf["rows"]), inf["ncol"]))
            if (m, n) != (len(inf["rows"]), inf["ncol"]):
                continue
            bad = []
            for j in inf["numeric"]:
                for i, r in enumerate(inf["rows"]):
                    x = vals[j * m + i]  # column-major
                    if r[j] is not None and x != float(r[j]):
                        bad.append((inf["cols"][j], i + 1, x, r[j]))
            ok(not bad, "%s: octave %s numbers differ from json: %r" % (inf["name"], fn, bad[:3]))


def main():
    oct_bin, d, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    infos = []
    for n in names:
        try:
            infos.append(check(d, n))
        except Exception as e:  # a loader that raises is a failure, named
            ok(False, "%s: %s: %s" % (n, type(e).__name__, e))
    octave(oct_bin, d, infos)
    print("load_check: %d passed, %d failed" % (PASS, FAIL))
    sys.exit(1 if FAIL else 0)


if __name__ == "__main__":
    main()
