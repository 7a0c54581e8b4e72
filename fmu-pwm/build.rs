fn main() {
    fmi_build::build_script("../modelDescription/PwmModulator.xml");
}
