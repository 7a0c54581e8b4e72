//! Generates the variable table from the model description, and links a static, serial OpenBLAS (with LAPACK) for Clarabel's PSD cone, so the FMU's `.so`
//! depends on nothing but glibc and libgcc_s (SPEC §2).
fn main() {
    fmi_build::build_script("../modelDescription/DeltaSigmaModulator.xml");
    println!("cargo:rerun-if-changed=build.rs");
    let openblas = "/usr/lib/x86_64-linux-gnu/openblas-serial";
    let gcc = "/usr/lib/gcc/x86_64-linux-gnu/12";
    for (dir, lib, pkg) in [
        (openblas, "libopenblas.a", "libopenblas-serial-dev"),
        (gcc, "libgfortran.a", "libgfortran-12-dev"),
        (gcc, "libquadmath.a", "libgfortran-12-dev"),
    ] {
        if !std::path::Path::new(dir).join(lib).exists() {
            panic!("{dir}/{lib} not found: install the Debian package {pkg}");
        }
    }
    println!("cargo:rustc-link-search=native={openblas}");
    println!("cargo:rustc-link-search=native={gcc}");
    println!("cargo:rustc-link-lib=static=openblas");
    println!("cargo:rustc-link-lib=static=gfortran");
    println!("cargo:rustc-link-lib=static=quadmath");
}
