fn main() {
    fmi_build::build_script("../modelDescription/InductionMotor.xml");
}
