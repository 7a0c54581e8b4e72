"""The sweep's grid: its columns, the comma-list option types, the Cartesian product of the lists
and the keys that identify a cell and its design."""
import argparse
import itertools
import math

#: the NTF families a sweep covers (the modulator's `ntf_design` selector items)
NTF_FAMILIES = ("delsig", "motor_fir")
# grid columns (in CSV order) -> modulator variable, value type, designs it applies to
DESIGN_COLUMNS = {
    "order": ("order", int, ("delsig",)),
    "osr": ("osr", float, ("delsig",)),
    "h_inf": ("h_inf", float, ("delsig", "motor_fir")),
    "fir_order": ("fir_order", int, ("motor_fir",)),
    "design_slip": ("design_slip", float, ("motor_fir",)),
    "band_zero": ("fir_band_zero", int, ("motor_fir",)),
    "levels": ("quantizer_levels", int, ("delsig", "motor_fir")),
    "fs": ("fs", float, ("delsig", "motor_fir")),
}
PARAMS = ["ntf_design", *DESIGN_COLUMNS, "slip"]
# nesting of the grid, outermost first (the NTF family outside, the slip inside all)
GRID_ORDER = ["levels", "fs", "order", "osr", "fir_order", "design_slip", "band_zero", "h_inf"]
RESULTS = ["snr_db", "predicted_snr_db", "switching_rate", "y_peak", "overload", "wall_s", "error"]
COLUMNS = PARAMS + RESULTS
COLUMN_TYPES = {"ntf_design": str, "slip": float, **{c: t for c, (_, t, _) in DESIGN_COLUMNS.items()},
                "snr_db": float, "predicted_snr_db": float, "switching_rate": float, "y_peak": float,
                "overload": bool, "wall_s": float, "error": str}
BAND_ZERO_VAR = "fir_band_zero"


def _unique(values):
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _split(text):
    items = [s.strip() for s in str(text).split(",")]
    if not items or any(not s for s in items):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a comma-separated list without empty items")
    return items


def float_list(text):
    try:
        vals = [float(s) for s in _split(text)]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r}: values must be finite")
    return _unique(vals)


def int_list(text):
    vals = []
    for s in _split(text):
        try:
            f = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{s!r} is not an integer") from None
        if not math.isfinite(f) or f != int(f):
            raise argparse.ArgumentTypeError(f"{s!r} is not an integer")
        vals.append(int(f))
    return _unique(vals)


def bool_list(text):
    table = {"0": 0, "1": 1, "false": 0, "true": 1, "no": 0, "yes": 1, "off": 0, "on": 1}
    vals = []
    for s in _split(text):
        if s.lower() not in table:
            raise argparse.ArgumentTypeError(f"{s!r}: expected 0 or 1")
        vals.append(table[s.lower()])
    return _unique(vals)


def ntf_list(text):
    """NTF family names, or their `ntf_design` codes (resolved by `resolve_ntf` against the
    modulator's modelDescription)."""
    vals = []
    for s in _split(text):
        if not s.isdigit() and s.lower() not in NTF_FAMILIES:
            raise argparse.ArgumentTypeError(f"{s!r}: expected {' or '.join(NTF_FAMILIES)} (or their ntf_design codes)")
        vals.append(s if s.isdigit() else s.lower())
    return _unique(vals)


def resolve_ntf(values, codes):
    """`values` of ntf_list with codes replaced by names; `codes`: the modulator's ntf_design
    selector ({name: code}). Raises SystemExit for a code that is not a sweep family."""
    names = {v: k for k, v in codes.items()}
    out = []
    for s in values:
        name = names.get(int(s)) if s.isdigit() else s
        if name not in NTF_FAMILIES:
            raise SystemExit(f"--ntf {s}: expected {' or '.join(NTF_FAMILIES)} "
                             f"({', '.join(f'{n} = {codes[n]}' for n in NTF_FAMILIES if n in codes)})")
        out.append(name)
    return _unique(out)


def fmu_defaults(modulator, motor):
    """Start values of the grid's parameters in the FMUs' modelDescription (FmuFile each)."""
    mv, tv = modulator.vars, motor.vars
    out = {}
    for col, (var, kind, _) in DESIGN_COLUMNS.items():
        if var == BAND_ZERO_VAR:
            start = mv[var].start if var in mv else "false"
            out[col] = [1 if str(start).lower() in ("true", "1") else 0]
        else:
            out[col] = [kind(float(mv[var].start))]
    code = int(mv["ntf_design"].start)
    names = {v: k for k, v in modulator.selectors["ntf_design"].items()}
    out["ntf_design"] = [names[code] if names.get(code) in NTF_FAMILIES else NTF_FAMILIES[0]]
    out["slip"] = [float(tv["slip"].start)]
    return out


def build_grid(lists):
    """Cells in order: designs (NTF family, then each applicable parameter) outer, slip inner.
    A parameter that does not apply to a family is None and not multiplied in."""
    cells = []
    for ntf in lists["ntf_design"]:
        cols = [c for c in GRID_ORDER if ntf in DESIGN_COLUMNS[c][2]]
        for combo in itertools.product(*(lists[c] for c in cols), lists["slip"]):
            cell = {"ntf_design": ntf, **{c: None for c in DESIGN_COLUMNS}}
            cell.update(zip(cols, combo[:-1]))
            cell["slip"] = combo[-1]
            cells.append(cell)
    return cells


def cell_key(cell):
    return tuple(None if cell.get(c) is None else COLUMN_TYPES[c](cell[c]) for c in PARAMS)


def design_key(cell):
    return cell_key(cell)[:-1]
