//! Generates the variable table from the model description.
fn main() {
    fmi_build::build_script("../modelDescription/VectorDeltaSigmaModulator.xml");
    println!("cargo:rerun-if-changed=build.rs");
}
