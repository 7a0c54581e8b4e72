"""The .fmu archives: layout, self-contained binaries, GUID agreement."""
import pathlib
import re
import subprocess
import zipfile

import pytest
from conftest import MODELS, fmu_path

ALLOWED = {"linux-vdso.so.1", "libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2",
           "librt.so.1", "ld-linux-x86-64.so.2", "libgcc_s.so.1"}


@pytest.mark.parametrize("name", MODELS)
def test_layout_and_self_contained_binary(name, tmp_path):
    fmu = fmu_path(name)
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        assert {"modelDescription.xml", f"binaries/linux64/{name}.so", "documentation/index.html"} <= names
        xml = z.read("modelDescription.xml").decode()
        so = tmp_path / f"{name}.so"
        so.write_bytes(z.read(f"binaries/linux64/{name}.so"))
        html = z.read("documentation/index.html").decode()
    guid = re.search(r'guid="([^"]+)"', xml).group(1)
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}", guid)
    assert guid.encode() in so.read_bytes(), "the binary must carry the XML's GUID"
    assert guid in html and "fmpy" in html
    out = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = {line.split()[0].split("/")[-1] for line in out.splitlines() if line.strip()}
    assert libs <= ALLOWED, f"unexpected dependencies: {libs - ALLOWED}"


# Symbols of Clarabel's PSD cone (BLAS, LAPACK, the Fortran runtime), which only the KYP SDP
# cross-check tests link: the shipped modulator solves SOCPs and must carry none of them.
DENSE_LINEAR_ALGEBRA = {"dgemm_": "exact", "dsyevr_": "exact", "dpotrf_": "exact", "_gfortran": "prefix"}


def symbol_names(so, dynamic):
    """Names in the dynamic (nm -D) or the full (nm) symbol table of a shared library."""
    out = subprocess.run(["nm", "-D" if dynamic else "-a", str(so)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()}


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
@pytest.mark.parametrize("table", ["nm -D", "nm"])
@pytest.mark.parametrize("symbol", list(DENSE_LINEAR_ALGEBRA))
def test_modulator_links_no_blas_lapack_or_fortran(symbol, table, fmi, tmp_path, modulator_fmu):
    fmu = modulator_fmu if fmi == "2.0" else str(pathlib.Path(modulator_fmu).parent / "fmi3" / "DeltaSigmaModulator.fmu")
    member = "binaries/linux64/DeltaSigmaModulator.so" if fmi == "2.0" else "binaries/x86_64-linux/DeltaSigmaModulator.so"
    so = tmp_path / "DeltaSigmaModulator.so"
    with zipfile.ZipFile(fmu) as z:
        so.write_bytes(z.read(member))
    names = symbol_names(so, dynamic=table == "nm -D")
    # The tables are read: the exported FMI functions are in both.
    assert {"fmi2DoStep", "fmi3DoStep"} <= names, f"{table} lists no FMI functions"
    if DENSE_LINEAR_ALGEBRA[symbol] == "exact":
        found = sorted(n for n in names if n == symbol)
    else:
        found = sorted(n for n in names if n.startswith(symbol))
    assert not found, f"{table} of the shipped modulator lists {found[:5]}"
