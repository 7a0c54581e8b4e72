"""The sweep's files: sweep.csv (appended as cells finish, rewritten sorted at the end),
sweep.parquet, and the fingerprint in sweep.json of what the cells depend on besides the grid."""
import csv
import hashlib
import math
import os

from ..paper import AMPLITUDE, FREQUENCY
from .grid import COLUMN_TYPES, COLUMNS

DASK_ERROR = "dask: "      # the task was lost (a worker died, ...)
PYTHON_ERROR = "python: "  # an exception outside the FMU calls (a bug here)
RETRIED = (DASK_ERROR, PYTHON_ERROR)  # rows whose error starts so are run again by the next run


def _fmt(col, v):
    if v is None or (isinstance(v, float) and math.isnan(v) and col != "snr_db"):
        return ""
    if col == "overload":
        return "True" if v else "False"
    if isinstance(v, float):
        return repr(v)
    if col == "error":
        return str(v).replace("\r", " ").replace("\n", " ")
    return str(v)


def _parse(col, s):
    if s == "" or s is None:
        return None
    kind = COLUMN_TYPES[col]
    if kind is bool:
        return s.strip().lower() in ("true", "1")
    if kind is int:
        return int(float(s))
    return kind(s)


def read_rows(path):
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise SystemExit(f"{path}: not a sweep.csv (missing columns {missing}); use another --out")
        return [{c: _parse(c, r[c]) for c in COLUMNS} for r in reader]


def write_rows(path, rows):
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([_fmt(c, r.get(c)) for c in COLUMNS])
    os.replace(tmp, path)


class RowAppender:
    """Appends each finished row to sweep.csv at once, so that an interrupted sweep keeps it."""

    def __init__(self, path):
        new = not path.exists() or path.stat().st_size == 0
        self.f = open(path, "a", newline="", encoding="utf-8")
        self.w = csv.writer(self.f)
        if new:
            self.w.writerow(COLUMNS)
            self.f.flush()

    def add(self, row):
        self.w.writerow([_fmt(c, row.get(c)) for c in COLUMNS])
        self.f.flush()

    def close(self):
        self.f.close()


def write_parquet(path, rows):
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    kinds = {str: pa.string(), int: pa.int64(), float: pa.float64(), bool: pa.bool_()}
    schema = pa.schema([(c, kinds[COLUMN_TYPES[c]]) for c in COLUMNS])
    table = pa.Table.from_pydict({c: [r.get(c) for r in rows] for c in COLUMNS}, schema=schema)
    pq.write_table(table, str(path))
    return True


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def fingerprint(args, motor):
    """What makes two runs' cells the same cells besides the grid columns."""
    return {"seconds": args.seconds, "skip": args.skip, "motor_params": motor,
            "v_ref": f"{AMPLITUDE:g}*sin(2*pi*{FREQUENCY:g}*t)",
            "modulator_sha256": sha256(args.modulator), "motor_sha256": sha256(args.motor)}
