//! Generates the variable table from the model description. The static BLAS and LAPACK of
//! Clarabel's PSD cone are linked by the `lapack-static` crate.
fn main() {
    fmi_build::build_script("../modelDescription/DeltaSigmaModulator.xml");
    println!("cargo:rerun-if-changed=build.rs");
}
