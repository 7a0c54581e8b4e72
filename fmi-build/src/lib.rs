//! Build-time side of the FMI layer. The XML in `modelDescription/` is the single source of
//! truth: this crate parses it, checks that it is a consistent FMI 2.0 co-simulation
//! description (value references, ModelStructure), derives the GUID from its text, writes the
//! FMI 3.0 description of the same FMU from it ([`fmi3`]), and generates the Rust variable
//! table each FMU compiles against. The packager (`src/main.rs`) uses the same functions, so
//! the GUID in the binary, the FMI 2.0 `guid` and the FMI 3.0 `instantiationToken` cannot
//! differ.

pub use fmi_export::{Causality, VarType, Variability};
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;

/// Placeholder for the GUID in the source XML, replaced when packaging.
pub const GUID_PLACEHOLDER: &str = "@GUID@";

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

/// The causality a description's attribute names (`local` where it names none).
fn causality_of(name: &str, attr: Option<&str>) -> Result<Causality, String> {
    let a = attr.unwrap_or("local");
    Causality::from_name(a).ok_or_else(|| format!("{name}: unknown causality {a:?}"))
}

/// The variability a description's attribute names (`continuous` where it names none).
fn variability_of(name: &str, attr: Option<&str>) -> Result<Variability, String> {
    let a = attr.unwrap_or("continuous");
    Variability::from_name(a).ok_or_else(|| format!("{name}: unknown variability {a:?}"))
}

#[derive(Clone, Debug)]
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub var_type: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub start: Option<String>,
    pub unit: Option<String>,
    /// The physical quantity (`quantity`), required on every Real with a unit.
    pub quantity: Option<String>,
    /// One of the unit's [`DisplayUnit`]s (`displayUnit`).
    pub display_unit: Option<String>,
    pub declared_type: Option<String>,
    pub min: Option<String>,
    pub max: Option<String>,
    pub nominal: Option<String>,
    /// Model Exchange: the 1-based index of the state this variable is the derivative of.
    pub derivative: Option<usize>,
    pub description: String,
}

/// The vendor annotation tool whose content only the FMI 3.0 description has: FMI 3.0
/// variables (the structural parameter `samples_per_step`, Float64 block ports with a
/// `<Dimension variable=".."/>`, FMI-3-only scalars) with value references above `time`'s, so
/// that every value reference of the FMI 2.0 description stays. The FMI 2.0 description is
/// the source without this `Tool` ([`fmi2_source`]), byte for byte the file as it was before.
pub const FMI3_TOOL: &str = "deltasigma-drive-fmi3";

/// A variable of the FMI-3-only section.
#[derive(Clone, Debug, Default)]
pub struct Fmi3Variable {
    /// `UInt64` (the structural parameter) or `Float64`.
    pub tag: String,
    pub name: String,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub start: Option<String>,
    pub min: Option<String>,
    pub max: Option<String>,
    pub unit: Option<String>,
    pub quantity: Option<String>,
    pub display_unit: Option<String>,
    pub description: String,
    /// The structural parameter whose value is the array's size.
    pub dimension: Option<String>,
    /// The FMI 2.0 scalar input this block input replaces (vendor attribute `replaces`).
    pub replaces: Option<String>,
}

/// A `<DisplayUnit>` of a `<Unit>`: shown value = `factor` * value + `offset` (FMI 2.0 and 3.0
/// alike).
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayUnit {
    pub unit: String,
    pub name: String,
    pub factor: f64,
    pub offset: f64,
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
    /// The display units of `units`, in source order.
    pub display_units: Vec<DisplayUnit>,
    /// 1-based indices listed in ModelStructure/Outputs and /InitialUnknowns.
    pub outputs: Vec<usize>,
    pub initial_unknowns: Vec<usize>,
    /// The FMI-3-only variables ([`FMI3_TOOL`]), in source order.
    pub fmi3_variables: Vec<Fmi3Variable>,
    /// The description has `<ModelExchange>` beside `<CoSimulation>` (same modelIdentifier).
    pub model_exchange: bool,
    /// 1-based indices listed in ModelStructure/Derivatives: the state derivatives, in the
    /// order of the continuous-state vector.
    pub derivatives: Vec<usize>,
    /// `providesDirectionalDerivative` of `<CoSimulation>` (and `<ModelExchange>`, which must
    /// agree: one binary): the model implements the Jacobian hook.
    pub provides_directional_derivative: bool,
    /// `maxOutputDerivativeOrder` of `<CoSimulation>` (0 if absent): the model implements the
    /// output-derivative hook up to this order.
    pub max_output_derivative_order: u32,
    /// `canInterpolateInputs` of `<CoSimulation>` (false if absent): the model implements
    /// the input-derivative hook (FMI 2.0 only: FMI 3.0 has no input derivatives).
    pub can_interpolate_inputs: bool,
    /// The `dependencies` (and `dependenciesKind`) of ModelStructure/Outputs and
    /// /Derivatives, for the unknowns that state them.
    pub dependencies: Vec<Dependencies>,
}

/// What one unknown of ModelStructure/Outputs or /Derivatives depends on: 1-based indices of
/// the knowns (inputs, continuous states), each with its kind ("dependent" unless stated).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dependencies {
    pub unknown: usize,
    pub knowns: Vec<(usize, String)>,
}

/// FMI 2.0's `dependenciesKind` values.
const DEPENDENCY_KINDS: [&str; 5] = ["dependent", "constant", "fixed", "tunable", "discrete"];

/// `(name, unit, quantity, displayUnit)` of each Real (FMI 2.0) and Float64 (FMI 3.0 only).
type RealUnits<'a> = (
    &'a str,
    &'a Option<String>,
    &'a Option<String>,
    &'a Option<String>,
);

impl ModelDescription {
    /// The unit attributes of every Real and FMI-3-only Float64, in source order.
    pub fn real_units(&self) -> impl Iterator<Item = RealUnits<'_>> {
        let reals = self
            .variables
            .iter()
            .filter(|v| v.var_type == VarType::Real)
            .map(|v| (v.name.as_str(), &v.unit, &v.quantity, &v.display_unit));
        let fmi3 = self
            .fmi3_variables
            .iter()
            .filter(|v| v.tag == "Float64")
            .map(|v| (v.name.as_str(), &v.unit, &v.quantity, &v.display_unit));
        reals.chain(fmi3)
    }
}

/// The source XML without the FMI-3-only [`FMI3_TOOL`] (and without `VendorAnnotations` if
/// that was its only tool), each removed with its lines: the FMI 2.0 description's text.
pub fn fmi2_source(xml: &str) -> String {
    let Ok(root) = dom::parse(xml) else {
        return xml.to_string();
    };
    let Some(va) = root.child("VendorAnnotations") else {
        return xml.to_string();
    };
    let tools: Vec<&dom::Element> = va.children_named("Tool").collect();
    let Some(tool) = tools.iter().find(|t| t.attr("name") == Some(FMI3_TOOL)) else {
        return xml.to_string();
    };
    let only = tools.len() == 1;
    let outer = if only { &va.outer } else { &tool.outer };
    let mut start = outer.start;
    while start > 0 && matches!(xml.as_bytes()[start - 1], b' ' | b'\t') {
        start -= 1;
    }
    let mut end = outer.end;
    if xml[end..].starts_with('\n') {
        end += 1;
    }
    if only && xml[..start].ends_with("\n\n") {
        start -= 1; // the blank line before VendorAnnotations
    }
    format!("{}{}", &xml[..start], &xml[end..])
}

/// The GUID of the FMI 2.0 FMU: that of its description's text, [`fmi2_source`].
pub fn fmi2_guid(xml: &str) -> String {
    guid(&fmi2_source(xml))
}

/// The FMI 3.0 instantiationToken: the GUID (SPEC §10), the same binary serving both.
pub fn instantiation_token(xml: &str) -> String {
    fmi2_guid(xml)
}

/// Reads the [`FMI3_TOOL`] section.
fn parse_fmi3(root: &dom::Element, md: &mut ModelDescription) -> Result<(), String> {
    let tools = root
        .children_named("VendorAnnotations")
        .flat_map(|va| va.children_named("Tool"))
        .filter(|t| t.attr("name") == Some(FMI3_TOOL));
    for tool in tools {
        for el in &tool.children {
            let a = |k: &str| el.attr(k).map(str::to_string);
            let name =
                a("name").ok_or_else(|| format!("{FMI3_TOOL}: <{}> without name", el.name))?;
            if !matches!(el.name.as_str(), "UInt64" | "Float64") {
                return Err(format!(
                    "{FMI3_TOOL}: {name}: only UInt64 and Float64 variables"
                ));
            }
            let dims: Vec<&dom::Element> = el.children_named("Dimension").collect();
            if dims.len() > 1 || el.children.len() != dims.len() {
                return Err(format!(
                    "{name}: at most one <Dimension variable=\"..\"/> inside"
                ));
            }
            md.fmi3_variables.push(Fmi3Variable {
                tag: el.name.clone(),
                value_reference: a("valueReference")
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| format!("{name}: bad valueReference"))?,
                causality: causality_of(&name, a("causality").as_deref())?,
                variability: variability_of(&name, a("variability").as_deref())?,
                start: a("start"),
                min: a("min"),
                max: a("max"),
                unit: a("unit"),
                quantity: a("quantity"),
                display_unit: a("displayUnit"),
                description: a("description").unwrap_or_default(),
                dimension: match dims.first() {
                    Some(d) => Some(
                        d.attr("variable")
                            .ok_or_else(|| format!("{name}: Dimension without variable"))?
                            .to_string(),
                    ),
                    None => None,
                },
                replaces: a("replaces"),
                name,
            });
        }
    }
    Ok(())
}

/// The FMI-3-only variables are consistent: value references unique (none an FMI 2.0 one or `time`'s), one
/// UInt64 structural parameter (fixed, with start/min/max), arrays sized by it (inputs with a
/// start value, replacing an FMI 2.0 Real input of the same unit), Float64 scalar parameters.
fn check_fmi3(md: &ModelDescription) -> Result<(), String> {
    let time_vr = time_value_reference(md);
    let mut seen = HashSet::new();
    let sps: Vec<&Fmi3Variable> = md
        .fmi3_variables
        .iter()
        .filter(|v| v.tag == "UInt64")
        .collect();
    if sps.len() > 1 {
        return Err(format!("{FMI3_TOOL}: at most one structural parameter"));
    }
    for v in &md.fmi3_variables {
        let n = &v.name;
        let fmi2_vr = md
            .variables
            .iter()
            .any(|w| w.value_reference == v.value_reference);
        if v.value_reference == time_vr || fmi2_vr || !seen.insert(v.value_reference) {
            return Err(format!(
                "{n}: valueReference {} must be unique, not an FMI 2.0 variable's nor time's {time_vr}",
                v.value_reference
            ));
        }
        if md.variables.iter().any(|w| &w.name == n) {
            return Err(format!("{n}: also an FMI 2.0 variable"));
        }
        if let Some(u) = &v.unit {
            if !md.units.contains(u) {
                return Err(format!("{n}: unit {u} not in UnitDefinitions"));
            }
        }
        let num = |x: &Option<String>| x.as_deref().and_then(|s| s.parse::<u64>().ok());
        match (v.tag.as_str(), &v.dimension) {
            ("UInt64", _) => {
                if v.causality != Causality::StructuralParameter
                    || v.variability != Variability::Fixed
                    || v.dimension.is_some()
                {
                    return Err(format!(
                        "{n}: a UInt64 must be a scalar structuralParameter, fixed"
                    ));
                }
                let (Some(s), Some(lo), Some(hi)) = (num(&v.start), num(&v.min), num(&v.max))
                else {
                    return Err(format!("{n}: start, min and max required"));
                };
                if !(1 <= lo && lo <= s && s <= hi) {
                    return Err(format!("{n}: need 1 <= min <= start <= max"));
                }
            }
            (_, Some(d)) => {
                if sps.first().map(|p| &p.name) != Some(d) {
                    return Err(format!(
                        "{n}: Dimension variable {d} is not the structural parameter"
                    ));
                }
                if !matches!(v.causality, Causality::Input | Causality::Output)
                    || v.variability != Variability::Continuous
                {
                    return Err(format!("{n}: a block port is a continuous input or output"));
                }
                if (v.causality == Causality::Input) != v.start.is_some() {
                    return Err(format!("{n}: start value required exactly for inputs"));
                }
                if let Some(r) = &v.replaces {
                    let ok = md.variables.iter().any(|w| {
                        &w.name == r
                            && w.causality == Causality::Input
                            && w.var_type == VarType::Real
                            && (&w.unit, &w.quantity, &w.display_unit)
                                == (&v.unit, &v.quantity, &v.display_unit)
                    });
                    if !ok || v.causality != Causality::Input {
                        return Err(format!("{n}: replaces {r}, which must be a Real input of the same unit, quantity and display unit (and {n} an input)"));
                    }
                }
            }
            (_, None) => {
                if v.causality != Causality::Parameter || v.start.is_none() || v.replaces.is_some()
                {
                    return Err(format!(
                        "{n}: an FMI-3-only scalar must be a Float64 parameter with a start value"
                    ));
                }
            }
        }
    }
    Ok(())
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
        display_units: display_units(&root)?,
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
                // OSP libcosim and Ecos drop Enumeration variables and then run the default
                // model silently, so selectors are Integer parameters (see [`Selector`]).
                Some("Enumeration") => return Err(format!(
                    "{name}: Enumeration variables are dropped by OSP libcosim and Ecos; declare it an Integer selector"
                )),
                _ => VarType::Real,
            },
            causality: causality_of(&name, sv.attr("causality"))?,
            variability: variability_of(&name, sv.attr("variability"))?,
            start: attr("start"),
            unit: attr("unit"),
            quantity: attr("quantity"),
            display_unit: attr("displayUnit"),
            declared_type: attr("declaredType"),
            min: attr("min"),
            max: attr("max"),
            nominal: attr("nominal"),
            derivative: match attr("derivative") {
                None => None,
                Some(d) => Some(
                    d.parse()
                        .map_err(|_| format!("{name}: derivative {d} is not an index"))?,
                ),
            },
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
    md.derivatives = indices("Derivatives")?;
    md.dependencies = ["Outputs", "Derivatives"]
        .into_iter()
        .flat_map(|list| grandchildren("ModelStructure", list))
        .flat_map(|l| l.children_named("Unknown"))
        .filter_map(|u| parse_dependencies(u).transpose())
        .collect::<Result<_, _>>()?;
    md.provides_directional_derivative = provides_directional_derivative(&root)?;
    md.can_interpolate_inputs = match root
        .child("CoSimulation")
        .and_then(|cs| cs.attr("canInterpolateInputs"))
    {
        None | Some("false") => false,
        Some("true") => true,
        Some(v) => {
            return Err(format!(
                "CoSimulation/@canInterpolateInputs = {v:?}: true or false"
            ))
        }
    };
    md.max_output_derivative_order = match root
        .child("CoSimulation")
        .and_then(|cs| cs.attr("maxOutputDerivativeOrder"))
    {
        None => 0,
        Some(v) => v.parse().map_err(|_| {
            format!("CoSimulation/@maxOutputDerivativeOrder = {v:?}: a non-negative integer")
        })?,
    };
    if let Some(me) = root.child("ModelExchange") {
        md.model_exchange = true;
        if me.attr("modelIdentifier") != Some(md.model_identifier.as_str()) {
            return Err(
                "ModelExchange/@modelIdentifier must be CoSimulation's (one binary)".into(),
            );
        }
    }
    parse_fmi3(&root, &mut md)?;
    check(&md)?;
    check_fmi3(&md)?;
    check_quantities(&md)?;
    Ok(md)
}

/// An `<Unknown>`'s `dependencies` and `dependenciesKind` (None without `dependencies`).
fn parse_dependencies(u: &dom::Element) -> Result<Option<Dependencies>, String> {
    let unknown = u.attr("index").and_then(|v| v.parse().ok()).unwrap_or(0);
    let Some(list) = u.attr("dependencies") else {
        if u.attr("dependenciesKind").is_some() {
            return Err(format!(
                "Unknown {unknown}: dependenciesKind without dependencies"
            ));
        }
        return Ok(None);
    };
    let knowns: Vec<usize> = list
        .split_whitespace()
        .map(|k| {
            k.parse()
                .map_err(|_| format!("Unknown {unknown}: dependency {k:?} is not an index"))
        })
        .collect::<Result<_, _>>()?;
    let kinds: Vec<String> = match u.attr("dependenciesKind") {
        None => vec!["dependent".to_string(); knowns.len()],
        Some(k) => k.split_whitespace().map(str::to_string).collect(),
    };
    if kinds.len() != knowns.len() {
        return Err(format!(
            "Unknown {unknown}: {} dependencies and {} dependenciesKind",
            knowns.len(),
            kinds.len()
        ));
    }
    if let Some(k) = kinds
        .iter()
        .find(|k| !DEPENDENCY_KINDS.contains(&k.as_str()))
    {
        return Err(format!(
            "Unknown {unknown}: dependenciesKind {k:?} is not one of {DEPENDENCY_KINDS:?}"
        ));
    }
    Ok(Some(Dependencies {
        unknown,
        knowns: knowns.into_iter().zip(kinds).collect(),
    }))
}

/// The `<DisplayUnit>`s of UnitDefinitions, `factor` (default 1, finite, not 0) and `offset`
/// (default 0, finite) as numbers.
fn display_units(root: &dom::Element) -> Result<Vec<DisplayUnit>, String> {
    let mut out = Vec::new();
    for u in root
        .children_named("UnitDefinitions")
        .flat_map(|d| d.children_named("Unit"))
    {
        let unit = u.attr("name").unwrap_or_default();
        for d in u.children_named("DisplayUnit") {
            let name = d.attr("name").unwrap_or_default();
            let number = |a: &str, default: f64| -> Result<f64, String> {
                match d.attr(a) {
                    None => Ok(default),
                    Some(x) => x
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| format!("unit {unit}: display unit {name}: {a} {x:?}")),
                }
            };
            let (factor, offset) = (number("factor", 1.0)?, number("offset", 0.0)?);
            if name.is_empty() || factor == 0.0 {
                return Err(format!(
                    "unit {unit}: a display unit needs a name and a factor other than 0"
                ));
            }
            if out
                .iter()
                .any(|o: &DisplayUnit| o.unit == unit && o.name == name)
            {
                return Err(format!("unit {unit}: display unit {name} twice"));
            }
            out.push(DisplayUnit {
                unit: unit.to_string(),
                name: name.to_string(),
                factor,
                offset,
            });
        }
    }
    Ok(out)
}

/// Every Real (FMI 2.0) and Float64 (FMI 3.0 only) with a unit states its `quantity`; a
/// `displayUnit` is one of its unit's display units.
fn check_quantities(md: &ModelDescription) -> Result<(), String> {
    for (name, unit, quantity, display) in md.real_units() {
        if let (Some(u), None) = (unit, quantity) {
            return Err(format!("{name}: unit {u} without a quantity"));
        }
        if let Some(d) = display {
            let u = unit.as_deref().unwrap_or_default();
            if !md.display_units.iter().any(|x| x.unit == u && &x.name == d) {
                return Err(format!(
                    "{name}: displayUnit {d} is not a display unit of unit {u:?}"
                ));
            }
        }
    }
    Ok(())
}

/// `providesDirectionalDerivative` (`false` if absent), the same on both interfaces.
fn provides_directional_derivative(root: &dom::Element) -> Result<bool, String> {
    const A: &str = "providesDirectionalDerivative";
    let mut value = None;
    for interface in ["CoSimulation", "ModelExchange"] {
        let Some(e) = root.child(interface) else {
            continue;
        };
        let v = match e.attr(A) {
            None | Some("false") => false,
            Some("true") => true,
            Some(other) => return Err(format!("{interface}/@{A} = {other:?}: true or false")),
        };
        if value.is_some_and(|first| first != v) {
            return Err(format!(
                "{A} differs between CoSimulation and ModelExchange"
            ));
        }
        value = Some(v);
    }
    Ok(value.unwrap_or(false))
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
        if v.variability == Variability::Tunable && v.var_type != VarType::Real {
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
        let needs_start = matches!(v.causality, Causality::Parameter | Causality::Input);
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
    let outputs = indices(&|v| v.causality == Causality::Output);
    if md.outputs != outputs {
        return Err(format!(
            "ModelStructure/Outputs must list {outputs:?}, lists {:?}",
            md.outputs
        ));
    }
    check_states(md)?;
    check_dependencies(md)?;
    let states: Vec<usize> = md.variables.iter().filter_map(|v| v.derivative).collect();
    let initial: Vec<usize> = indices(&|v| {
        v.causality == Causality::Output
            || v.causality == Causality::CalculatedParameter
            || v.derivative.is_some()
    })
    .into_iter()
    .chain(states)
    .collect::<std::collections::BTreeSet<_>>()
    .into_iter()
    .collect();
    if md.initial_unknowns != initial {
        return Err(format!(
            "ModelStructure/InitialUnknowns must list {initial:?}, lists {:?}",
            md.initial_unknowns
        ));
    }
    Ok(())
}

/// Every dependency is a known: an input or (Model Exchange) a continuous state, listed once
/// in ascending order.
fn check_dependencies(md: &ModelDescription) -> Result<(), String> {
    let states: HashSet<usize> = md.variables.iter().filter_map(|v| v.derivative).collect();
    for d in &md.dependencies {
        let name = |i: usize| md.variables.get(i.wrapping_sub(1)).map_or("?", |v| &v.name);
        for w in d.knowns.windows(2) {
            if w[0].0 >= w[1].0 {
                return Err(format!(
                    "{}: dependencies must be ascending and distinct ({} before {})",
                    name(d.unknown),
                    w[0].0,
                    w[1].0
                ));
            }
        }
        for &(k, _) in &d.knowns {
            let input = md
                .variables
                .get(k.wrapping_sub(1))
                .is_some_and(|v| v.causality == Causality::Input);
            if !input && !states.contains(&k) {
                return Err(format!(
                    "{}: dependency {k} ({}) is neither an input nor a continuous state",
                    name(d.unknown),
                    name(k)
                ));
            }
        }
    }
    Ok(())
}

/// Model Exchange: ModelStructure/Derivatives lists exactly the variables with a `derivative`
/// attribute, in order; each is a continuous Real local whose state is a continuous Real
/// output or local (one derivative per state); only a Model Exchange description has any.
fn check_states(md: &ModelDescription) -> Result<(), String> {
    let with_derivative: Vec<usize> = md
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.derivative.is_some())
        .map(|(i, _)| i + 1)
        .collect();
    if md.derivatives != with_derivative {
        return Err(format!(
            "ModelStructure/Derivatives must list {with_derivative:?} (the variables with a derivative attribute), lists {:?}",
            md.derivatives
        ));
    }
    if !md.derivatives.is_empty() && !md.model_exchange {
        return Err("state derivatives without <ModelExchange>".into());
    }
    let continuous_real = |v: &Variable| {
        v.var_type == VarType::Real
            && v.variability == Variability::Continuous
            && matches!(v.causality, Causality::Output | Causality::Local)
    };
    let mut states = HashSet::new();
    for d in md.derivatives.iter().map(|&i| &md.variables[i - 1]) {
        let i = d.derivative.expect("listed");
        let state = md
            .variables
            .get(i.wrapping_sub(1))
            .ok_or_else(|| format!("{}: derivative {i} is not a variable index", d.name))?;
        if !continuous_real(d) || d.causality != Causality::Local || !continuous_real(state) {
            return Err(format!(
                "{}: a state derivative is a continuous Real local of a continuous Real output or local state, {} is not",
                d.name, state.name
            ));
        }
        if state.derivative.is_some() || !states.insert(i) {
            return Err(format!(
                "{}: {} is a derivative itself or has two",
                d.name, state.name
            ));
        }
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
    if v.var_type != VarType::Integer || v.causality != Causality::Parameter {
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

/// The FMI 2.0 XML as packaged into the .fmu: [`fmi2_source`], the placeholder replaced by
/// the GUID.
pub fn packaged_xml(xml: &str) -> String {
    fmi2_source(xml).replace(GUID_PLACEHOLDER, &fmi2_guid(xml))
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
        .collect::<String>()
        .trim_end_matches('_') // der(x) → DER_X
        .to_string()
}

/// A variable as the layer's table holds it (the entry [`generate_rust`] writes). Its name and
/// String start value are leaked, to be `'static` as in the generated table: for the build
/// script and for tests that read a model description at run time.
pub fn layer_variable(v: &Variable) -> fmi_export::Variable {
    use fmi_export::Start;
    let leak = |x: &str| -> &'static str { Box::leak(x.to_string().into_boxed_str()) };
    let start = v.start.as_deref().map(|x| match v.var_type {
        VarType::Real => Start::Real(x.parse().expect("Real start")),
        VarType::Integer => Start::Integer(x.parse().expect("Integer start")),
        VarType::Boolean => Start::Boolean(x == "true" || x == "1"),
        VarType::String => Start::String(leak(x)),
    });
    let causality = match v.causality {
        Causality::Independent | Causality::StructuralParameter => {
            panic!(
                "{}: causality {} is the layer's",
                v.name,
                v.causality.name()
            )
        }
        c => c,
    };
    let variability = v.variability;
    fmi_export::Variable {
        name: leak(&v.name),
        vr: v.value_reference,
        ty: v.var_type,
        causality,
        variability,
        start,
        min: bound_value(&v.min),
        max: bound_value(&v.max),
    }
}

/// One FMU of the list `fmus.txt`: its model name (`modelDescription/<model>.xml`, the
/// modelIdentifier) and the cargo package whose cdylib implements it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FmuEntry {
    pub model: String,
    pub package: String,
}

impl FmuEntry {
    /// The package's crate name (`-` as `_`), as in its library `lib<crate>.so`.
    pub fn crate_name(&self) -> String {
        self.package.replace('-', "_")
    }
}

/// The lines of an FMU list: `<ModelName> <cargo package>`; blank lines and lines starting
/// with `#` are skipped.
pub fn parse_fmu_list(text: &str) -> Result<Vec<FmuEntry>, String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
            [model, package] => Ok(FmuEntry {
                model: model.to_string(),
                package: package.to_string(),
            }),
            _ => Err(format!(
                "fmus.txt: `{l}` is not `<ModelName> <cargo package>`"
            )),
        })
        .collect()
}

/// The workspace root (the directory of `fmus.txt` and `modelDescription/`).
pub fn workspace_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The workspace's FMUs, from `fmus.txt`; panics if it cannot be read or parsed.
pub fn fmus() -> Vec<FmuEntry> {
    let path = workspace_root().join("fmus.txt");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    parse_fmu_list(&text).unwrap_or_else(|e| panic!("{e}"))
}

/// The source XML of a model, `modelDescription/<model>.xml`; panics if it cannot be read.
pub fn source_xml(model: &str) -> String {
    let path = workspace_root()
        .join("modelDescription")
        .join(format!("{model}.xml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Rust source with the model's identity and variable table, for `include!` by the FMU crate.
/// A `min`/`max` attribute's value.
fn bound_value(x: &Option<String>) -> Option<f64> {
    x.as_ref()
        .map(|x| x.parse::<f64>().expect("numeric min/max"))
}

/// A `min`/`max` attribute as the Rust of an `Option<f64>`.
fn bound(x: &Option<String>) -> String {
    match bound_value(x) {
        None => "None".into(),
        Some(x) => format!("Some({x:?})"),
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
    writeln!(s, "pub const GUID: &str = {:?};", fmi2_guid(xml)).unwrap();
    writeln!(
        s,
        "pub const INSTANTIATION_TOKEN: &str = {:?};",
        instantiation_token(xml)
    )
    .unwrap();
    writeln!(
        s,
        "pub const LOG_CATEGORIES: &[&str] = &{:?};",
        md.log_categories
    )
    .unwrap();
    writeln!(s, "pub const VARIABLES: &[fmi_export::Variable] = &[").unwrap();
    for v in &md.variables {
        let lv = layer_variable(v);
        let start = match lv.start {
            None => "None".to_string(),
            Some(x) => format!("Some(fmi_export::Start::{x:?})"),
        };
        writeln!(
            s,
            "    fmi_export::Variable {{ name: {:?}, vr: {}, ty: fmi_export::VarType::{:?}, causality: fmi_export::Causality::{:?}, variability: fmi_export::Variability::{:?}, start: {start}, min: {min}, max: {max} }},",
            v.name, v.value_reference, lv.ty, lv.causality, lv.variability, min = bound(&v.min), max = bound(&v.max)
        )
        .unwrap();
    }
    writeln!(s, "];").unwrap();
    write_blocks(&mut s, md);
    write_continuous_states(&mut s, md);
    write_dependencies(&mut s, md);
    writeln!(s, "/// Value references, named after the variables.").unwrap();
    writeln!(s, "#[allow(dead_code)]\npub mod vr {{").unwrap();
    for (name, vr) in md
        .variables
        .iter()
        .map(|v| (&v.name, v.value_reference))
        .chain(
            md.fmi3_variables
                .iter()
                .map(|v| (&v.name, v.value_reference)),
        )
    {
        writeln!(s, "    pub const {}: u32 = {vr};", const_name(name)).unwrap();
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

/// `DEPENDENCIES`: (unknown, [(known, kind)]) by value reference, for each unknown of
/// ModelStructure/Outputs and /Derivatives that lists its dependencies (the others depend
/// on every known).
fn write_dependencies(s: &mut String, md: &ModelDescription) {
    let vr = |i: usize| md.variables[i - 1].value_reference;
    writeln!(
        s,
        "#[allow(dead_code)]\npub const DEPENDENCIES: &[(u32, &[(u32, &str)])] = &["
    )
    .unwrap();
    for d in &md.dependencies {
        let knowns: Vec<String> = d
            .knowns
            .iter()
            .map(|(k, kind)| format!("({}, {kind:?})", vr(*k)))
            .collect();
        writeln!(s, "    ({}, &[{}]),", vr(d.unknown), knowns.join(", ")).unwrap();
    }
    writeln!(s, "];").unwrap();
}

/// `MODEL_EXCHANGE`, the capabilities (`PROVIDES_DIRECTIONAL_DERIVATIVE`,
/// `MAX_OUTPUT_DERIVATIVE_ORDER`) and `CONTINUOUS_STATES`: the state
/// vector in ModelStructure/Derivatives order, each state with its derivative and nominal
/// value (1 unless stated).
fn write_continuous_states(s: &mut String, md: &ModelDescription) {
    writeln!(s, "pub const MODEL_EXCHANGE: bool = {};", md.model_exchange).unwrap();
    writeln!(
        s,
        "pub const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = {};",
        md.provides_directional_derivative
    )
    .unwrap();
    writeln!(
        s,
        "pub const MAX_OUTPUT_DERIVATIVE_ORDER: u32 = {};",
        md.max_output_derivative_order
    )
    .unwrap();
    writeln!(
        s,
        "pub const CAN_INTERPOLATE_INPUTS: bool = {};",
        md.can_interpolate_inputs
    )
    .unwrap();
    writeln!(
        s,
        "pub const CONTINUOUS_STATES: &[fmi_export::ContinuousState] = &["
    )
    .unwrap();
    for d in md.derivatives.iter().map(|&i| &md.variables[i - 1]) {
        let state = &md.variables[d.derivative.expect("checked") - 1];
        let nominal: f64 = state
            .nominal
            .as_deref()
            .map_or(1.0, |x| x.parse().expect("numeric nominal"));
        writeln!(
            s,
            "    fmi_export::ContinuousState {{ state: {}, derivative: {}, nominal: {nominal:?} }},",
            state.value_reference, d.value_reference
        )
        .unwrap();
    }
    writeln!(s, "];").unwrap();
}

/// `BLOCKS`: the FMI-3-only section as the layer's [`fmi_export::Blocks`].
fn write_blocks(s: &mut String, md: &ModelDescription) {
    let var = |v: &Fmi3Variable| {
        let (causality, variability) = (v.causality, v.variability);
        let start = match &v.start {
            Some(x) => format!(
                "Some(fmi_export::Start::Real({:?}))",
                x.parse::<f64>().expect("Float64 start")
            ),
            None => "None".into(),
        };
        format!(
            "fmi_export::Variable {{ name: {:?}, vr: {}, ty: fmi_export::VarType::Real, causality: fmi_export::Causality::{causality:?}, variability: fmi_export::Variability::{variability:?}, start: {start}, min: None, max: None }}",
            v.name, v.value_reference
        )
    };
    writeln!(
        s,
        "pub const BLOCKS: fmi_export::Blocks = fmi_export::Blocks {{"
    )
    .unwrap();
    match md.fmi3_variables.iter().find(|v| v.tag == "UInt64") {
        Some(p) => {
            let n =
                |x: &Option<String>| x.as_deref().unwrap_or("1").parse::<u64>().expect("UInt64");
            writeln!(
                s,
                "    samples_per_step: Some(fmi_export::StructuralParameter {{ name: {:?}, vr: {}, start: {}, min: {}, max: {} }}),",
                p.name, p.value_reference, n(&p.start), n(&p.min), n(&p.max)
            )
            .unwrap();
        }
        None => writeln!(s, "    samples_per_step: None,").unwrap(),
    }
    writeln!(s, "    ports: &[").unwrap();
    for v in md.fmi3_variables.iter().filter(|v| v.dimension.is_some()) {
        let scalar = v
            .replaces
            .as_ref()
            .and_then(|r| md.variables.iter().find(|w| &w.name == r))
            .map_or("None".to_string(), |w| {
                format!("Some({})", w.value_reference)
            });
        writeln!(
            s,
            "        fmi_export::BlockPort {{ var: {}, scalar: {scalar} }},",
            var(v)
        )
        .unwrap();
    }
    writeln!(s, "    ],\n    fmi3_variables: &[").unwrap();
    for v in md
        .fmi3_variables
        .iter()
        .filter(|v| v.dimension.is_none() && v.tag == "Float64")
    {
        writeln!(s, "        {},", var(v)).unwrap();
    }
    writeln!(s, "    ],\n}};").unwrap();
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
pub mod platform;
pub mod terminals;

#[cfg(test)]
mod tests {
    use super::*;

    fn source(name: &str) -> String {
        source_xml(name)
    }

    #[test]
    fn every_model_description_parses_and_is_consistent() {
        let fmus = fmus();
        assert!(!fmus.is_empty());
        for fmu in fmus {
            let md = parse(&source(&fmu.model)).unwrap();
            assert_eq!(md.model_identifier, fmu.model);
            assert!(!md.outputs.is_empty());
        }
    }

    #[test]
    fn fmu_lists_parse() {
        let l = parse_fmu_list("# a comment\n\nA fmu-a\n  B fmu-b-c  \n").unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(
            (l[1].model.as_str(), l[1].crate_name()),
            ("B", "fmu_b_c".into())
        );
        assert!(parse_fmu_list("A").is_err());
        assert!(parse_fmu_list("A b c").is_err());
    }

    #[test]
    fn guid_changes_with_the_text_and_is_substituted() {
        let xml = source("InductionMotor");
        let g = fmi2_guid(&xml);
        assert_eq!(g.len(), 38);
        assert_ne!(g, fmi2_guid(&xml.replace("17.7", "17.8")));
        assert!(packaged_xml(&xml).contains(&format!("guid=\"{g}\"")));
    }

    #[test]
    fn the_fmi2_description_is_the_source_without_the_fmi3_section() {
        // The GUIDs of the FMI 2.0 FMUs as recorded (a hash of their FMI 2.0 text): the
        // FMI-3-only section must not change them. Recorded after the display units,
        // quantities, Jacobians and run-time tunables entered the descriptions; a change of the FMI 2.0 text is a decision:
        // record the new GUID here.
        for (name, guid) in [
            (
                "DeltaSigmaModulator",
                "{b1039c47-23e9-808c-389d-2d8c5ba27337}",
            ),
            ("InductionMotor", "{dcad61e3-98d1-9726-1a93-393d9f919ecd}"),
            ("ThreePhaseSource", "{a9a9586c-5ce0-ab7b-a978-dd1e1ffe8631}"),
        ] {
            let xml = source(name);
            assert_eq!(fmi2_guid(&xml), guid, "{name}");
            assert!(!packaged_xml(&xml).contains(FMI3_TOOL));
            assert_eq!(instantiation_token(&xml), guid);
            let md = parse(&xml).unwrap();
            assert_eq!(md.fmi3_variables[0].name, "samples_per_step");
            let md2 = parse(&fmi2_source(&xml)).unwrap();
            assert!(md2.fmi3_variables.is_empty());
            assert_eq!(md2.variables.len(), md.variables.len());
        }
    }

    #[test]
    fn fmi3_section_is_checked() {
        let xml = source("DeltaSigmaModulator");
        let low = xml.replace(
            r#"name="v_out_block" valueReference="39""#,
            r#"name="v_out_block" valueReference="3""#,
        );
        assert!(parse(&low).unwrap_err().contains("must be unique"));
        let wrong = xml.replace(r#"replaces="v_ref""#, r#"replaces="v_out""#);
        assert!(parse(&wrong).unwrap_err().contains("replaces v_out"));
        let rs = generate_rust(&parse(&xml).unwrap(), &xml);
        assert!(rs.contains("pub const SAMPLES_PER_STEP: u32 = 37;"));
        assert!(rs.contains("scalar: Some(26)"));
    }

    #[test]
    fn wrong_model_structure_is_rejected() {
        let motor = source("InductionMotor");
        let xml = motor.replace(
            "<Unknown index=\"29\" dependencies=\"27\" dependenciesKind=\"tunable\"/>",
            "",
        );
        assert!(parse(&xml).unwrap_err().contains("Outputs"));
        let on_output = motor.replace(
            "<Unknown index=\"29\" dependencies=\"27\"",
            "<Unknown index=\"29\" dependencies=\"17\"",
        );
        assert!(parse(&on_output)
            .unwrap_err()
            .contains("dependency 17 (i_a) is neither an input nor a continuous state"));
        let unordered = motor.replace(
            "dependencies=\"23 24 25 26\"",
            "dependencies=\"24 23 25 26\"",
        );
        assert!(parse(&unordered).unwrap_err().contains("ascending"));
        let short = motor.replace(
            "dependencies=\"27\" dependenciesKind=\"tunable\"",
            "dependencies=\"27\" dependenciesKind=\"fixed fixed\"",
        );
        assert!(parse(&short)
            .unwrap_err()
            .contains("1 dependencies and 2 dependenciesKind"));
        let kind = motor.replace(
            "dependencies=\"27\" dependenciesKind=\"tunable\"",
            "dependencies=\"27\" dependenciesKind=\"linear\"",
        );
        assert!(parse(&kind)
            .unwrap_err()
            .contains("\"linear\" is not one of"));
        let no_state = motor.replace(
            "<Unknown index=\"40\" dependencies=\"13 14 15 32 33\" dependenciesKind=\"fixed fixed fixed tunable tunable\"/>\n    </Derivatives>",
            "</Derivatives>",
        );
        assert!(parse(&no_state)
            .unwrap_err()
            .contains("Derivatives must list"));
        let not_initial = motor.replace(
            "<Unknown index=\"33\"/>\n      <Unknown index=\"34\"/>",
            "<Unknown index=\"34\"/>",
        );
        assert!(parse(&not_initial).unwrap_err().contains("InitialUnknowns"));
        let of_input = motor.replace(r#"derivative="33""#, r#"derivative="13""#);
        assert!(parse(&of_input)
            .unwrap_err()
            .contains("a state derivative is"));
        let no_me = motor.replace(
            "<ModelExchange\n    modelIdentifier=\"InductionMotor\"",
            "<ModelExchange\n    modelIdentifier=\"Other\"",
        );
        assert!(parse(&no_me)
            .unwrap_err()
            .contains("ModelExchange/@modelIdentifier"));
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
    fn display_units_are_the_exact_conversions() {
        use std::f64::consts::PI;
        // (display unit, its unit, shown value of 1 unit): 1 rad/s = 60/(2 pi) rpm,
        // 1 rad = 180/pi deg, a ratio of 1 = 100 %.
        let exact = [
            ("rpm", "rad/s", 60.0 / (2.0 * PI)),
            ("deg", "rad", 180.0 / PI),
            ("%", "1", 100.0),
        ];
        let mut seen = HashSet::new();
        for fmu in fmus() {
            let md = parse(&source(&fmu.model)).unwrap();
            for d in &md.display_units {
                let &(_, unit, factor) = exact
                    .iter()
                    .find(|e| e.0 == d.name)
                    .unwrap_or_else(|| panic!("{}: display unit {} unchecked", fmu.model, d.name));
                assert_eq!((d.unit.as_str(), d.offset), (unit, 0.0), "{}", d.name);
                assert_eq!(d.factor, factor, "{}", d.name); // bit for bit
                seen.insert(d.name.clone());
            }
        }
        assert_eq!(seen.len(), exact.len());
    }

    #[test]
    fn every_real_with_a_unit_has_a_quantity_and_speeds_angles_slips_a_display_unit() {
        let mut n = 0;
        for fmu in fmus() {
            let md = parse(&source(&fmu.model)).unwrap();
            for (name, unit, quantity, display) in md.real_units() {
                assert_eq!(unit.is_some(), quantity.is_some(), "{}: {name}", fmu.model);
                let want = match unit.as_deref() {
                    Some("rad/s") => Some("rpm"),
                    Some("rad") => Some("deg"),
                    Some("1") => Some("%"),
                    _ => None,
                };
                assert_eq!(display.as_deref(), want, "{}: {name}", fmu.model);
                n += usize::from(want.is_some());
            }
        }
        // w_m, w_m_start, w_m_block, start_phase, slip, slip_actual, slip_block (motor),
        // design_slip, eval_slip (modulator), carrier_phase (PWM), phase (source),
        // design_slip (vector modulator)
        assert_eq!(n, 12);
        let motor = parse(&source("InductionMotor")).unwrap();
        let v = |name: &str| motor.variables.iter().find(|v| v.name == name).unwrap();
        assert_eq!(v("w_m").quantity.as_deref(), Some("AngularVelocity"));
        assert_eq!(v("slip_actual").unit.as_deref(), Some("1"));
    }

    #[test]
    fn quantities_and_display_units_are_checked() {
        let xml = source("InductionMotor");
        let no_quantity = xml.replace(r#"quantity="Torque" unit="N.m""#, r#"unit="N.m""#);
        assert!(parse(&no_quantity)
            .unwrap_err()
            .contains("unit N.m without a quantity"));
        let wrong_unit = xml.replace(
            r#"unit="rad/s" displayUnit="rpm" nominal="100""#,
            r#"unit="rad/s" displayUnit="deg" nominal="100""#,
        );
        assert!(parse(&wrong_unit)
            .unwrap_err()
            .contains("w_m: displayUnit deg is not a display unit of unit \"rad/s\""));
        let block = xml.replace(
            r#"quantity="Slip" unit="1" displayUnit="%"><Dimension"#,
            r#"quantity="Slip" unit="1" displayUnit="percent"><Dimension"#,
        );
        assert!(parse(&block)
            .unwrap_err()
            .contains("slip_block: displayUnit"));
        let zero = xml.replace(r#"factor="100""#, r#"factor="0""#);
        assert!(parse(&zero).unwrap_err().contains("factor other than 0"));
        let twice = xml.replace(
            r#"<DisplayUnit name="%" factor="100"/>"#,
            r#"<DisplayUnit name="%" factor="100"/><DisplayUnit name="%" factor="1"/>"#,
        );
        assert!(parse(&twice).unwrap_err().contains("display unit % twice"));
        let replaced = xml.replacen(
            r#"quantity="Voltage" unit="V" start="0"><Dimension"#,
            r#"quantity="ElectricPotential" unit="V" start="0"><Dimension"#,
            1,
        );
        assert!(parse(&replaced)
            .unwrap_err()
            .contains("v_a_block: replaces v_a"));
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
