"""Every FMU's binaries for Windows x64 and 64-bit ARM Linux, read from the packaged archives:
where each version puts them, what the Windows DLL imports (system DLLs of every Windows 10+
only, no MinGW runtime DLL) and exports (the native library's fmi2*/fmi3* functions), that no
binary carries a path of the build machine, and that fmpy sees the platforms. They run under
Wine and qemu-user in scripts/test-platforms (the conformance suite, the figures against
linux64's)."""
import shutil
import struct
import subprocess
import zipfile

import fmpy
import pytest
from conftest import MODELS, fmu_path

from drive_study.fmu import DIST

pytestmark = pytest.mark.cross

#: the binaries of an archive, by FMI version: (platform folder, file name extension)
PLATFORMS = {
    2: (("linux64", "so"), ("win64", "dll"), ("aarch64-linux", "so")),
    3: (("x86_64-linux", "so"), ("x86_64-windows", "dll"), ("aarch64-linux", "so")),
}

#: DLLs the Windows binary may import: each is part of every Windows 10 and later
#: (bcryptprimitives.dll: ProcessPrng, which Rust's standard library uses for random keys;
#: api-ms-win-core-synch-l1-2-0.dll: WaitOnAddress, an API set of Windows 8 and later).
WINDOWS_SYSTEM_DLLS = {"kernel32.dll", "ntdll.dll", "msvcrt.dll", "userenv.dll", "ws2_32.dll",
                       "bcryptprimitives.dll", "api-ms-win-core-synch-l1-2-0.dll"}

#: what an aarch64 library may need: glibc's libraries and libgcc_s, as the native one
ARM_LIBRARIES = {"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "librt.so.1",
                 "ld-linux-aarch64.so.1", "libgcc_s.so.1"}

CROSS_BUILT = shutil.which("x86_64-w64-mingw32-gcc") is not None and shutil.which("aarch64-linux-gnu-gcc") is not None


def fmu_file(name, version):
    return fmu_path(name) if version == 2 else str(DIST / "fmi3" / f"{name}.fmu")


def binaries(name, version):
    with zipfile.ZipFile(fmu_file(name, version)) as z:
        return {n: z.read(n) for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")}


def require_cross(found):
    if not found and not CROSS_BUILT:
        pytest.skip("no cross toolchain here (scripts/setup installs it): native binaries only")


# ---- PE (the Windows DLL) ------------------------------------------------------------------

def pe_sections(data):
    """(machine, [(virtual address, virtual size, raw offset)], data directories) of a PE image."""
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[pe:pe + 4] == b"PE\0\0"
    machine, nsections, _, _, _, opt_size, _ = struct.unpack_from("<HHIIIHH", data, pe + 4)
    opt = pe + 24
    assert struct.unpack_from("<H", data, opt)[0] == 0x20B, "PE32+ (64-bit) expected"
    ndirs = struct.unpack_from("<I", data, opt + 108)[0]
    dirs = [struct.unpack_from("<II", data, opt + 112 + 8 * i) for i in range(ndirs)]
    sections = []
    for i in range(nsections):
        s = opt + opt_size + 40 * i
        vsize, va, _, raw = struct.unpack_from("<IIII", data, s + 8)
        sections.append((va, vsize, raw))
    return machine, sections, dirs


def rva_to_offset(sections, rva):
    for va, vsize, raw in sections:
        if va <= rva < va + vsize:
            return raw + rva - va
    raise ValueError(f"RVA {rva:#x} in no section")


def c_string(data, offset):
    return data[offset:data.index(b"\0", offset)].decode()


def pe_imports(data):
    """The names of the DLLs a PE image imports (the import directory, entry 1)."""
    _, sections, dirs = pe_sections(data)
    offset, names = rva_to_offset(sections, dirs[1][0]), []
    while True:
        entry = struct.unpack_from("<IIIII", data, offset)
        if entry == (0, 0, 0, 0, 0):
            return names
        names.append(c_string(data, rva_to_offset(sections, entry[3])))
        offset += 20


def pe_exports(data):
    """The names a PE image exports (the export directory, entry 0)."""
    _, sections, dirs = pe_sections(data)
    d = rva_to_offset(sections, dirs[0][0])
    count = struct.unpack_from("<I", data, d + 24)[0]                       # NumberOfNames
    table = rva_to_offset(sections, struct.unpack_from("<I", data, d + 32)[0])  # AddressOfNames
    return [c_string(data, rva_to_offset(sections, struct.unpack_from("<I", data, table + 4 * i)[0]))
            for i in range(count)]


def elf_exports(so_bytes, tmp_path):
    path = tmp_path / "lib.so"
    path.write_bytes(so_bytes)
    out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()[-1].startswith("fmi")}


def elf_needed(so_bytes):
    """DT_NEEDED of a 64-bit little-endian ELF library, and its e_machine."""
    machine = struct.unpack_from("<H", so_bytes, 18)[0]
    shoff, = struct.unpack_from("<Q", so_bytes, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", so_bytes, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", so_bytes, shoff + i * shentsize) for i in range(shnum)]
    dynamic = next(s for s in sections if s[1] == 6)   # SHT_DYNAMIC
    strtab = sections[dynamic[6]]                       # sh_link: its string table
    needed = []
    for k in range(dynamic[5] // 16):
        tag, value = struct.unpack_from("<qQ", so_bytes, dynamic[4] + 16 * k)
        if tag == 1:   # DT_NEEDED
            needed.append(c_string(so_bytes, strtab[4] + value))
    return machine, needed


# ---- the tests ------------------------------------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", MODELS)
def test_each_version_carries_the_three_platforms_in_its_folders(name, version):
    found = binaries(name, version)
    expected = {f"binaries/{d}/{name}.{ext}" for d, ext in PLATFORMS[version]}
    require_cross(len(found) > 1)
    assert set(found) == expected
    # The two versions carry the same binary per platform (one library exports both ABIs).
    other = binaries(name, 5 - version)
    assert sorted(found.values(), key=len) == sorted(other.values(), key=len)


@pytest.mark.parametrize("name", MODELS)
def test_the_windows_dll_imports_only_system_dlls_and_exports_every_fmi_function(name, tmp_path):
    found = binaries(name, 2)
    require_cross(f"binaries/win64/{name}.dll" in found)
    dll = found[f"binaries/win64/{name}.dll"]
    machine, _, _ = pe_sections(dll)
    assert machine == 0x8664, "x86-64 (IMAGE_FILE_MACHINE_AMD64)"
    imports = {n.lower() for n in pe_imports(dll)}
    assert imports <= WINDOWS_SYSTEM_DLLS, f"imports beyond Windows' own DLLs: {imports - WINDOWS_SYSTEM_DLLS}"
    assert not {n for n in imports if "gcc" in n or "pthread" in n or "stdc++" in n}, "a MinGW runtime DLL"
    exports = set(pe_exports(dll))
    native = elf_exports(found[f"binaries/linux64/{name}.so"], tmp_path)
    assert len(native) >= 119 and exports == native, sorted(exports ^ native)


@pytest.mark.parametrize("name", MODELS)
def test_the_arm_library_is_aarch64_needs_only_glibc_and_exports_every_fmi_function(name, tmp_path):
    found = binaries(name, 3)
    require_cross(f"binaries/aarch64-linux/{name}.so" in found)
    so = found[f"binaries/aarch64-linux/{name}.so"]
    machine, needed = elf_needed(so)
    assert machine == 183, "EM_AARCH64"
    assert set(needed) <= ARM_LIBRARIES, set(needed) - ARM_LIBRARIES
    assert elf_exports(so, tmp_path) == elf_exports(found[f"binaries/x86_64-linux/{name}.so"], tmp_path)


@pytest.mark.parametrize("name", MODELS)
def test_no_binary_carries_a_path_of_the_build_machine(name):
    found = binaries(name, 2)
    require_cross(len(found) > 1)
    for member, data in found.items():
        if member.startswith("binaries/linux64/"):
            continue   # the native build (pinned toolchain) as it always was; see the README
        for path in (b"/root/", b"/home/", b"/work/", b"/usr/lib/rustlib", b"/build/"):
            assert path not in data, f"{member} carries {path.decode()}"


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_lists_the_windows_platform(version):
    found = fmpy.supported_platforms(fmu_file("InductionMotor", version))
    require_cross(len(found) > 1)
    # fmpy 0.3.32 names the platforms the FMI 2.0 way for either version (x86_64-windows is
    # "win64"), and has no name for aarch64-linux (it loads it on an ARM host all the same)
    assert {"linux64", "win64"} <= set(found), found
