//! Build-time side of the FMI layer. The XML in `modelDescription/` is the single source of
//! truth: this crate parses it, checks that it is a consistent FMI 2.0 co-simulation
//! description (value references, ModelStructure), derives the GUID from its text, writes the
//! FMI 3.0 description of the same FMU from it ([`fmi3`]), and generates the Rust variable
//! table each FMU compiles against. The packager (`src/main.rs`) uses the same functions, so
//! the GUID in the binary, the FMI 2.0 `guid` and the FMI 3.0 `instantiationToken` cannot
//! differ.

use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;

/// Placeholder for the GUID in the source XML, replaced when packaging.
pub const GUID_PLACEHOLDER: &str = "@GUID@";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
    /// Parsed only to be refused: OSP libcosim and Ecos drop Enumeration variables and then
    /// run the default model silently, so selectors are Integer parameters (see [`Selector`]).
    Enumeration,
}

/// A selector: an Integer parameter whose values name alternatives (which NTF, which motor
/// model). Declared in the XML's `VendorAnnotations` (tool `deltasigma-drive`) as
/// `<Selector name=".." variable=".."><Item name=".." value=".." description=".."/></Selector>`;
/// the build checks the variable's `min`/`max` and that its description lists every
/// `value = name`, and generates a module of constants named after the selector.
#[derive(Clone, Debug, Default)]
pub struct Selector {
    pub variable: String,
    /// (name, value, description)
    pub items: Vec<(String, i32, String)>,
}

#[derive(Clone, Debug)]
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub var_type: VarType,
    pub causality: String,
    pub variability: String,
    pub start: Option<String>,
    pub unit: Option<String>,
    pub declared_type: Option<String>,
    pub min: Option<String>,
    pub max: Option<String>,
    pub description: String,
}

#[derive(Clone, Debug, Default)]
pub struct ModelDescription {
    pub model_name: String,
    pub model_identifier: String,
    pub description: String,
    pub variables: Vec<Variable>,
    pub log_categories: Vec<String>,
    /// Each log category's description, in the order of `log_categories`.
    pub log_category_descriptions: Vec<String>,
    /// Selectors by name (from VendorAnnotations).
    pub selectors: BTreeMap<String, Selector>,
    pub units: Vec<String>,
    /// 1-based indices listed in ModelStructure/Outputs and /InitialUnknowns.
    pub outputs: Vec<usize>,
    pub initial_unknowns: Vec<usize>,
}

/// Parses a modelDescription.xml (FMI 2.0, co-simulation) and checks its consistency.
pub fn parse(xml: &str) -> Result<ModelDescription, String> {
    let root = dom::parse(xml)?;
    if root.name != "fmiModelDescription" {
        return Err(format!(
            "root element must be fmiModelDescription, got {}",
            root.name
        ));
    }
    if root.attr("fmiVersion") != Some("2.0") {
        return Err("fmiVersion must be 2.0".into());
    }
    let text = |e: &dom::Element, a: &str| e.attr(a).unwrap_or_default().to_string();
    let grandchildren = |outer: &'static str, inner: &'static str| {
        root.children_named(outer)
            .flat_map(move |o| o.children_named(inner))
    };
    let mut md = ModelDescription {
        model_name: text(&root, "modelName"),
        description: text(&root, "description"),
        model_identifier: root
            .child("CoSimulation")
            .map(|c| text(c, "modelIdentifier"))
            .unwrap_or_default(),
        units: grandchildren("UnitDefinitions", "Unit")
            .map(|u| text(u, "name"))
            .collect(),
        log_categories: grandchildren("LogCategories", "Category")
            .map(|c| text(c, "name"))
            .collect(),
        log_category_descriptions: grandchildren("LogCategories", "Category")
            .map(|c| text(c, "description"))
            .collect(),
        ..Default::default()
    };
    for sel in grandchildren("VendorAnnotations", "Tool").flat_map(|t| t.children_named("Selector"))
    {
        let name = sel.attr("name").ok_or("Selector without name")?.to_string();
        let variable = sel
            .attr("variable")
            .ok_or_else(|| format!("Selector {name} without variable"))?
            .to_string();
        let mut items = Vec::new();
        for item in sel.children_named("Item") {
            let value: i32 = item
                .attr("value")
                .and_then(|v| v.parse().ok())
                .ok_or("Item without integer value")?;
            items.push((text(item, "name"), value, text(item, "description")));
        }
        md.selectors.insert(name, Selector { variable, items });
    }
    for sv in grandchildren("ModelVariables", "ScalarVariable") {
        let name = sv
            .attr("name")
            .ok_or("ScalarVariable without name")?
            .to_string();
        let value_reference = sv
            .attr("valueReference")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| format!("{name}: bad valueReference"))?;
        let ty = sv.children.iter().find(|c| {
            matches!(
                c.name.as_str(),
                "Real" | "Integer" | "Boolean" | "String" | "Enumeration"
            )
        });
        let attr = |a: &str| ty.and_then(|t| t.attr(a)).map(str::to_string);
        md.variables.push(Variable {
            var_type: match ty.map(|t| t.name.as_str()) {
                Some("Integer") => VarType::Integer,
                Some("Boolean") => VarType::Boolean,
                Some("String") => VarType::String,
                Some("Enumeration") => VarType::Enumeration,
                _ => VarType::Real,
            },
            causality: sv.attr("causality").unwrap_or("local").to_string(),
            variability: sv.attr("variability").unwrap_or("continuous").to_string(),
            start: attr("start"),
            unit: attr("unit"),
            declared_type: attr("declaredType"),
            min: attr("min"),
            max: attr("max"),
            description: text(sv, "description"),
            name,
            value_reference,
        });
    }
    let indices = |list: &'static str| -> Result<Vec<usize>, String> {
        grandchildren("ModelStructure", list)
            .flat_map(|l| l.children_named("Unknown"))
            .map(|u| {
                u.attr("index")
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| "Unknown without index".to_string())
            })
            .collect()
    };
    md.outputs = indices("Outputs")?;
    md.initial_unknowns = indices("InitialUnknowns")?;
    check(&md)?;
    Ok(md)
}

/// The checks that make the XML and the code agree and keep fmpy's validator quiet.
fn check(md: &ModelDescription) -> Result<(), String> {
    if md.model_identifier.is_empty() {
        return Err("CoSimulation/@modelIdentifier missing".into());
    }
    let mut seen = HashSet::new();
    for v in &md.variables {
        if v.value_reference == u32::MAX {
            // FMI 3.0's `time` takes the value reference above the largest.
            return Err(format!(
                "{}: valueReference {} leaves none for FMI 3.0's time",
                v.name,
                u32::MAX
            ));
        }
        if !seen.insert(v.value_reference) {
            return Err(format!(
                "{}: valueReference {} used twice",
                v.name, v.value_reference
            ));
        }
        if let Some(u) = &v.unit {
            if !md.units.contains(u) {
                return Err(format!("{}: unit {u} not in UnitDefinitions", v.name));
            }
        }
        if v.var_type == VarType::Enumeration {
            return Err(format!(
                "{}: Enumeration variables are dropped by OSP libcosim and Ecos; declare it an Integer selector",
                v.name
            ));
        }
        if v.variability == "tunable" && v.var_type != VarType::Real {
            // the layer applies tunable parameters between steps on fmi2SetReal
            return Err(format!("{}: only Real parameters can be tunable", v.name));
        }
        fn num(x: &Option<String>) -> Option<Result<f64, &str>> {
            x.as_deref().map(|x| x.parse::<f64>().map_err(|_| x))
        }
        match (num(&v.min), num(&v.max), num(&v.start)) {
            (Some(Err(x)), _, _) | (_, Some(Err(x)), _) => {
                return Err(format!("{}: min/max {x} is not a number", v.name))
            }
            (lo, hi, Some(Ok(start)))
                if lo.is_some_and(|lo| lo.is_ok_and(|lo| start < lo))
                    || hi.is_some_and(|hi| hi.is_ok_and(|hi| start > hi)) =>
            {
                return Err(format!("{}: start {start} outside min/max", v.name))
            }
            _ => {}
        }
        let needs_start = matches!(v.causality.as_str(), "parameter" | "input");
        if needs_start != v.start.is_some() {
            return Err(format!(
                "{}: start value required exactly for parameters and inputs",
                v.name
            ));
        }
    }
    for (name, sel) in &md.selectors {
        check_selector(md, name, sel)?;
    }
    let indices = |pred: &dyn Fn(&Variable) -> bool| -> Vec<usize> {
        md.variables
            .iter()
            .enumerate()
            .filter(|(_, v)| pred(v))
            .map(|(i, _)| i + 1)
            .collect()
    };
    let outputs = indices(&|v| v.causality == "output");
    if md.outputs != outputs {
        return Err(format!(
            "ModelStructure/Outputs must list {outputs:?}, lists {:?}",
            md.outputs
        ));
    }
    let initial = indices(&|v| v.causality == "output" || v.causality == "calculatedParameter");
    if md.initial_unknowns != initial {
        return Err(format!(
            "ModelStructure/InitialUnknowns must list {initial:?}, lists {:?}",
            md.initial_unknowns
        ));
    }
    Ok(())
}

/// A selector's variable is an Integer parameter whose min/max span its items, whose start
/// is one of them, and whose description tells a user every value.
fn check_selector(md: &ModelDescription, name: &str, sel: &Selector) -> Result<(), String> {
    let v = md
        .variables
        .iter()
        .find(|v| v.name == sel.variable)
        .ok_or_else(|| format!("Selector {name}: no variable {}", sel.variable))?;
    if v.var_type != VarType::Integer || v.causality != "parameter" {
        return Err(format!(
            "{}: a selector must be an Integer parameter",
            v.name
        ));
    }
    let values: Vec<i32> = sel.items.iter().map(|i| i.1).collect();
    let (lo, hi) = (values.iter().min(), values.iter().max());
    let (Some(lo), Some(hi)) = (lo, hi) else {
        return Err(format!("Selector {name}: no items"));
    };
    let parse = |x: &Option<String>| x.as_deref().and_then(|s| s.parse::<i32>().ok());
    if parse(&v.min) != Some(*lo) || parse(&v.max) != Some(*hi) {
        return Err(format!(
            "{}: min/max must be {lo}/{hi}, the selector's values",
            v.name
        ));
    }
    if !parse(&v.start).is_some_and(|s| values.contains(&s)) {
        return Err(format!("{}: start must be one of {values:?}", v.name));
    }
    for (item, value, _) in &sel.items {
        if !v.description.contains(&format!("{value} = {item}")) {
            return Err(format!(
                "{}: description must list \"{value} = {item}\"",
                v.name
            ));
        }
    }
    Ok(())
}

/// 128-bit FNV-1a of the source XML, formatted as a GUID. Stable across builds and machines.
pub fn guid(xml: &str) -> String {
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    for b in xml.bytes() {
        h ^= b as u128;
        h = h.wrapping_mul(0x0000000001000000000000000000013B);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// The value reference of FMI 3.0's independent variable `time`: the layer's rule
/// ([`fmi_export::core::independent_value_reference`]), applied to the source's variables.
pub fn time_value_reference(md: &ModelDescription) -> u32 {
    let vrs: Vec<fmi_export::Variable> = md
        .variables
        .iter()
        .map(|v| fmi_export::Variable {
            name: "",
            vr: v.value_reference,
            ty: fmi_export::VarType::Real,
            causality: fmi_export::Causality::Local,
            variability: fmi_export::Variability::Continuous,
            start: None,
            min: None,
            max: None,
        })
        .collect();
    fmi_export::core::independent_value_reference(&vrs)
}

/// The FMI 2.0 XML as packaged into the .fmu: the placeholder replaced by the GUID.
pub fn packaged_xml(xml: &str) -> String {
    xml.replace(GUID_PLACEHOLDER, &guid(xml))
}

fn const_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// Rust source with the model's identity and variable table, for `include!` by the FMU crate.
/// A `min`/`max` attribute as the Rust of an `Option<f64>`.
fn bound(x: &Option<String>) -> String {
    match x {
        None => "None".into(),
        Some(x) => format!("Some({:?})", x.parse::<f64>().expect("numeric min/max")),
    }
}

pub fn generate_rust(md: &ModelDescription, xml: &str) -> String {
    let mut s = String::new();
    writeln!(
        s,
        "// Generated by fmi-build from the modelDescription XML. Do not edit."
    )
    .unwrap();
    writeln!(
        s,
        "pub const MODEL_IDENTIFIER: &str = {:?};",
        md.model_identifier
    )
    .unwrap();
    writeln!(s, "pub const GUID: &str = {:?};", guid(xml)).unwrap();
    writeln!(
        s,
        "pub const LOG_CATEGORIES: &[&str] = &{:?};",
        md.log_categories
    )
    .unwrap();
    writeln!(s, "pub const VARIABLES: &[fmi_export::Variable] = &[").unwrap();
    for v in &md.variables {
        let ty = match v.var_type {
            VarType::Real => "Real",
            VarType::Integer | VarType::Enumeration => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        };
        let start = match (&v.start, v.var_type) {
            (None, _) => "None".to_string(),
            (Some(x), VarType::Real) => format!(
                "Some(fmi_export::Start::Real({:?}))",
                x.parse::<f64>().expect("Real start")
            ),
            (Some(x), VarType::Integer | VarType::Enumeration) => {
                format!(
                    "Some(fmi_export::Start::Integer({}))",
                    x.parse::<i32>().expect("Integer start")
                )
            }
            (Some(x), VarType::Boolean) => format!(
                "Some(fmi_export::Start::Boolean({}))",
                x == "true" || x == "1"
            ),
            (Some(x), VarType::String) => format!("Some(fmi_export::Start::String({x:?}))"),
        };
        let causality = match v.causality.as_str() {
            "parameter" => "Parameter",
            "calculatedParameter" => "CalculatedParameter",
            "input" => "Input",
            "output" => "Output",
            "local" => "Local",
            other => panic!("{}: causality {other} not supported", v.name),
        };
        let variability = match v.variability.as_str() {
            "constant" => "Constant",
            "fixed" => "Fixed",
            "tunable" => "Tunable",
            "discrete" => "Discrete",
            "continuous" => "Continuous",
            other => panic!("{}: variability {other} not supported", v.name),
        };
        writeln!(
            s,
            "    fmi_export::Variable {{ name: {:?}, vr: {}, ty: fmi_export::VarType::{ty}, causality: fmi_export::Causality::{causality}, variability: fmi_export::Variability::{variability}, start: {start}, min: {min}, max: {max} }},",
            v.name, v.value_reference, min = bound(&v.min), max = bound(&v.max)
        )
        .unwrap();
    }
    writeln!(s, "];").unwrap();
    writeln!(s, "/// Value references, named after the variables.").unwrap();
    writeln!(s, "#[allow(dead_code)]\npub mod vr {{").unwrap();
    for v in &md.variables {
        writeln!(
            s,
            "    pub const {}: u32 = {};",
            const_name(&v.name),
            v.value_reference
        )
        .unwrap();
    }
    writeln!(s, "}}").unwrap();
    for (name, sel) in &md.selectors {
        writeln!(s, "/// Values of the selector {name} (variable `{}`).\n#[allow(dead_code)]\npub mod {} {{", sel.variable, name.to_lowercase()).unwrap();
        for (item, value, _) in &sel.items {
            writeln!(s, "    pub const {}: i32 = {value};", const_name(item)).unwrap();
        }
        writeln!(s, "}}").unwrap();
    }
    s
}

/// For an FMU crate's build.rs: parse `../modelDescription/<name>.xml`, fail the build on any
/// inconsistency (also one that keeps it from being written as FMI 3.0), and write
/// `$OUT_DIR/model_description.rs`.
pub fn build_script(xml_path: &str) {
    println!("cargo:rerun-if-changed={xml_path}");
    let xml = std::fs::read_to_string(xml_path).unwrap_or_else(|e| panic!("{xml_path}: {e}"));
    let md = parse(&xml).unwrap_or_else(|e| panic!("{xml_path}: {e}"));
    if let Err(e) = fmi3::model_description(&xml) {
        panic!("{xml_path}: as FMI 3.0: {e}");
    }
    let out = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("model_description.rs");
    std::fs::write(out, generate_rust(&md, &xml)).unwrap();
}

pub mod doc;
pub mod dom;
pub mod fmi3;
pub mod package;

#[cfg(test)]
mod tests {
    use super::*;

    fn source(name: &str) -> String {
        std::fs::read_to_string(format!(
            "{}/../modelDescription/{name}.xml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    #[test]
    fn both_model_descriptions_parse_and_are_consistent() {
        for name in ["InductionMotor", "DeltaSigmaModulator", "ThreePhaseSource"] {
            let md = parse(&source(name)).unwrap();
            assert_eq!(md.model_identifier, name);
            assert!(!md.outputs.is_empty());
        }
    }

    #[test]
    fn guid_changes_with_the_text_and_is_substituted() {
        let xml = source("InductionMotor");
        let g = guid(&xml);
        assert_eq!(g.len(), 38);
        assert_ne!(g, guid(&xml.replace("17.7", "17.8")));
        assert!(packaged_xml(&xml).contains(&format!("guid=\"{g}\"")));
    }

    #[test]
    fn wrong_model_structure_is_rejected() {
        let xml = source("InductionMotor").replace("<Unknown index=\"29\" dependencies=\"\"/>", "");
        assert!(parse(&xml).unwrap_err().contains("Outputs"));
    }

    #[test]
    fn selectors_generate_constants_and_need_min_max_and_documented_values() {
        let xml = source("DeltaSigmaModulator");
        let md = parse(&xml).unwrap();
        let sel = &md.selectors["NtfDesign"];
        assert_eq!(sel.variable, "ntf_design");
        assert!(generate_rust(&md, &xml)
            .contains("pub mod ntfdesign {\n    pub const DELSIG: i32 = 1;"));
        let undocumented = xml.replace("2 = motor_fir", "2 = fir");
        assert!(parse(&undocumented)
            .unwrap_err()
            .contains("\"2 = motor_fir\""));
        let wrong_max = xml.replace(r#"min="1" max="3""#, r#"min="1" max="4""#);
        assert!(parse(&wrong_max)
            .unwrap_err()
            .contains("min/max must be 1/3"));
    }

    #[test]
    fn enumeration_variables_are_refused() {
        let xml = source("InductionMotor").replace(
            r#"<Integer start="1" min="1" max="2"/>"#,
            r#"<Enumeration declaredType="MotorModel" start="1"/>"#,
        );
        assert!(parse(&xml)
            .unwrap_err()
            .contains("Enumeration variables are dropped"));
    }
}
