//! The design's value references and selector values, from the per-leg modulator's
//! description (the vector modulator's places its design variables at the same ones; its
//! test checks that).
fn main() {
    fmi_build::build_script("../modelDescription/DeltaSigmaModulator.xml");
    println!("cargo:rerun-if-changed=build.rs");
}
