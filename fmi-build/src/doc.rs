//! `documentation/index.html`, from the same sources as the XML. The first screen: the name,
//! what it is in two sentences (the hand-written part's `<p class="lead">`), the icon with its
//! ports (`ports.png`), the standard and a quick start (the hand-written part's first example);
//! then the parameter table, the figures drawn at build time (`drive_study.docfigs`), the rest of
//! the hand-written part (`modelDescription/<model>.html`), the platforms, the log categories,
//! every variable and the selector values. The FMI 3.0 archive's page speaks FMI 3.0 throughout:
//! its types, `time`, function and status names, and an example with fmpy's FMI 3.0 interface.

use crate::platform::Platform;
use crate::ModelDescription;
use fmi_export::{type_name, Causality, FmiVersion, VarType};

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The generated FMI 3.0 part: an fmpy example that runs as it stands, and the mapping of the
/// FMI 2.0 names the hand-written part uses.
fn fmi3_usage(md: &ModelDescription, time_vr: u32) -> String {
    let output = md
        .variables
        .iter()
        .find(|v| v.causality == Causality::Output && v.var_type == VarType::Real)
        .map(|v| v.name.as_str())
        .unwrap_or("time");
    let id = &md.model_identifier;
    let example = r#"from fmpy import read_model_description, extract
from fmpy.fmi3 import FMU3Slave

path = "@ID@.fmu"  # dist/fmi3/@ID@.fmu
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="@ID@")
fmu.instantiate()
fmu.enterInitializationMode(startTime=0.0)
fmu.exitInitializationMode()
t, h = 0.0, 1e-5
for k in range(100):
    fmu.doStep(t, h)   # fmpy raises on fmi3Error; fmi3Warning is not reported
    t += h
print(fmu.getFloat64([vr["time"], vr["@OUTPUT@"]]))
print(fmu.getFloat64([vr["time"]])[0])   # about 0.00100 (100 steps of 1e-5 s)
fmu.terminate()
fmu.freeInstance()
"#
    .replace("@ID@", id)
    .replace("@OUTPUT@", output);
    format!(
        "<h2 id=\"fmi-3-0-calls\">FMI 3.0 calls</h2>\n\
<p>Co-Simulation without Event Mode; the variables are Float64, Int32, Boolean and String, with\n\
the independent variable <code>time</code> (value reference {time_vr}). Start with\n\
<code>fmi3InstantiateCoSimulation</code> and <code>fmi3EnterInitializationMode(…, startTime, …)</code>;\n\
read and write with <code>fmi3GetFloat64</code>/<code>fmi3SetFloat64</code>, <code>fmi3GetInt32</code>/<code>fmi3SetInt32</code>;\n\
step with <code>fmi3DoStep</code>. Status codes <code>fmi3OK</code>, <code>fmi3Warning</code>,\n\
<code>fmi3Discard</code>, <code>fmi3Error</code>, <code>fmi3Fatal</code>. fmpy's\n\
<code>simulate_fmu</code> takes this FMU as it is; its FMI 3.0 interface step by step:</p>\n\
<pre>\n{}</pre>\n",
        escape(&example)
    )
}

/// The FMI 2.0 names of the hand-written text and their FMI 3.0 counterparts (longer names
/// first, so that no name is replaced inside a longer one), the selectors' type among them.
const FMI3_NAMES: &[(&str, &str)] = &[
    (
        "fmi2SetRealInputDerivatives",
        "fmi3SetFloat64 (input derivatives)",
    ),
    ("fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives"),
    (
        "fmi2GetDirectionalDerivative",
        "fmi3GetDirectionalDerivative",
    ),
    ("fmi2SerializeFMUstate", "fmi3SerializeFMUState"),
    ("fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep"),
    ("fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode"),
    ("fmi2SetContinuousStates", "fmi3SetContinuousStates"),
    ("fmi2GetContinuousStates", "fmi3GetContinuousStates"),
    ("fmi2GetEventIndicators", "fmi3GetEventIndicators"),
    ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
    ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    ("fmi2EnterEventMode", "fmi3EnterEventMode"),
    ("fmi2SetTime", "fmi3SetTime"),
    ("fmi2ExitInitializationMode", "fmi3ExitInitializationMode"),
    ("fmi2EnterInitializationMode", "fmi3EnterInitializationMode"),
    ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
    ("fmi2SetDebugLogging", "fmi3SetDebugLogging"),
    ("fmi2FreeFMUstate", "fmi3FreeFMUState"),
    ("fmi2GetFMUstate", "fmi3GetFMUState"),
    ("fmi2SetFMUstate", "fmi3SetFMUState"),
    ("fmi2Instantiate", "fmi3InstantiateCoSimulation"),
    ("fmi2GetInteger", "fmi3GetInt32"),
    ("fmi2SetInteger", "fmi3SetInt32"),
    ("fmi2GetBoolean", "fmi3GetBoolean"),
    ("fmi2SetBoolean", "fmi3SetBoolean"),
    ("fmi2GetString", "fmi3GetString"),
    ("fmi2SetString", "fmi3SetString"),
    ("fmi2Terminate", "fmi3Terminate"),
    ("fmi2GetReal", "fmi3GetFloat64"),
    ("fmi2SetReal", "fmi3SetFloat64"),
    ("fmi2DoStep", "fmi3DoStep"),
    ("fmi2Warning", "fmi3Warning"),
    ("fmi2Discard", "fmi3Discard"),
    ("fmi2Reset", "fmi3Reset"),
    ("fmi2Error", "fmi3Error"),
    ("fmi2Fatal", "fmi3Fatal"),
    ("fmi2False", "fmi3False"),
    ("fmi2True", "fmi3True"),
    ("fmi2OK", "fmi3OK"),
    ("FMU2Slave", "FMU3Slave"),
    // the type of the selectors
    ("Integer selector", "Int32 selector"),
    ("an Integer, not", "an Int32, not"),
    ("the Integer <code>", "the Int32 <code>"),
];

/// `text` (hand-written HTML outside code blocks) in FMI 3.0 names.
fn fmi3_names(text: &str) -> String {
    let mut out = text.to_string();
    for (two, three) in FMI3_NAMES {
        out = out.replace(two, three);
    }
    out
}

/// The hand-written part split for the page: the `<p class="lead">` paragraph (what the FMU is,
/// in two sentences), the first `<pre>` example (the quick start) and the rest, in order.
fn split_fragment(fragment: &str) -> (String, String, String) {
    let take = |text: &str, open: &str, close: &str| -> (String, String) {
        match text
            .find(open)
            .and_then(|a| text[a..].find(close).map(|b| (a, a + b + close.len())))
        {
            Some((a, b)) => (
                text[a..b].to_string(),
                format!("{}{}", &text[..a], &text[b..]),
            ),
            None => (String::new(), text.to_string()),
        }
    };
    let (lead, rest) = take(fragment, "<p class=\"lead\">", "</p>");
    let (quick, rest) = take(&rest, "<pre>", "</pre>");
    (lead, quick, rest)
}

/// The figures of a page: whether `ports.png` (the icon with its ports) is there, and each
/// figure's file and caption, in page order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figures {
    pub ports: bool,
    pub list: Vec<(String, String)>,
}

/// The parameter table: name, unit (display unit), default, domain, what it does.
fn parameter_table(version: FmiVersion, md: &ModelDescription) -> String {
    let mut rows = String::new();
    for v in md
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let t = type_name(version, v.var_type);
        let domain = match (&v.min, &v.max) {
            (Some(lo), Some(hi)) => format!("{lo} … {hi}"),
            (Some(lo), None) => format!("≥ {lo}"),
            (None, Some(hi)) => format!("≤ {hi}"),
            (None, None) => String::new(),
        };
        let unit = match (&v.unit, display_unit_cell(md, v)) {
            (Some(u), d) if !d.is_empty() => format!("{}, shown in {d}", escape(u)),
            (Some(u), _) => escape(u),
            (None, _) => String::new(),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{t}</td><td>{unit}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            escape(v.start.as_deref().unwrap_or("")),
            escape(&domain),
            escape(&v.description)
        ));
    }
    format!(
        "<h2>Parameters</h2>\n<div class=\"wide\"><table><tr><th>name</th><th>type</th><th>unit (display unit)</th><th>default</th><th>domain</th><th>what it does</th></tr>\n{rows}</table></div>\n"
    )
}

/// The figures section.
fn figures_html(figures: &Figures) -> String {
    if figures.list.is_empty() {
        return String::new();
    }
    let mut out = String::from("<h2>Figures</h2>\n");
    for (file, caption) in &figures.list {
        out.push_str(&format!(
            "<figure><img src=\"{}\" alt=\"{c}\"><figcaption>{c}</figcaption></figure>\n",
            escape(file),
            c = escape(caption)
        ));
    }
    out
}

/// The display unit column: the name and its conversion, shown = factor * value + offset.
fn display_unit_cell(md: &ModelDescription, v: &crate::Variable) -> String {
    let (Some(unit), Some(name)) = (&v.unit, &v.display_unit) else {
        return String::new();
    };
    let Some(d) = md
        .display_units
        .iter()
        .find(|d| &d.unit == unit && &d.name == name)
    else {
        return escape(name); // refused by crate::parse
    };
    // the dimensionless unit "1" reads as a bare number
    let of = |x: &str| match unit.as_str() {
        "1" => x.to_string(),
        u => format!("{x} {u}"),
    };
    let conversion = if d.offset == 0.0 {
        format!("{} = {} {name}", of("1"), d.factor)
    } else {
        format!("{} = ({} x + {}) {name}", of("x"), d.factor, d.offset)
    };
    format!("{} ({})", escape(name), escape(&conversion))
}

/// A row of the variables table, `ty` the type column.
fn variable_row(md: &ModelDescription, v: &crate::Variable, ty: &str) -> String {
    format!(
        "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
        escape(&v.name),
        v.value_reference,
        escape(ty),
        escape(v.causality.name()),
        escape(v.variability.name()),
        escape(v.start.as_deref().unwrap_or("")),
        escape(v.quantity.as_deref().unwrap_or("")),
        escape(v.unit.as_deref().unwrap_or("")),
        display_unit_cell(md, v),
        escape(&v.description)
    )
}

/// The hand-written part for the FMI 3.0 page: its text in FMI 3.0 names ([`fmi3_names`]), each
/// `<pre>` example that calls fmpy's FMI 2.0 interface directly (`fmpy.fmi2`, `FMU2Slave`),
/// which fails on an FMI 3.0 FMU, replaced by a pointer to the generated FMI 3.0 example; the
/// others (`simulate_fmu`) run on either.
fn fmi3_fragment(fragment: &str) -> String {
    let mut out = String::new();
    let mut rest = fragment;
    while let Some(start) = rest.find("<pre>") {
        let end = rest[start..]
            .find("</pre>")
            .map_or(rest.len(), |e| start + e + "</pre>".len());
        out.push_str(&fmi3_names(&rest[..start]));
        let block = &rest[start..end];
        if block.contains("fmpy.fmi2") || block.contains("FMU2Slave") {
            out.push_str(
                "<p><i>Driven step by step through fmpy's FMI 3.0 interface: see \
<a href=\"#fmi-3-0-calls\">FMI 3.0 calls</a> (<code>FMU3Slave</code>, \
<code>enterInitializationMode(startTime=…)</code>, <code>getFloat64</code>/<code>setFloat64</code>).</i></p>",
            );
        } else {
            out.push_str(block);
        }
        rest = &rest[end..];
    }
    out.push_str(&fmi3_names(rest));
    out
}

/// The page of `version`'s archive.
pub fn index_html(
    version: FmiVersion,
    md: &ModelDescription,
    xml: &str,
    fragment: &str,
    platforms: &[Platform],
    figures: &Figures,
) -> String {
    let mut rows = String::new();
    let time_vr = crate::time_value_reference(md);
    if version == FmiVersion::Fmi3 {
        rows.push_str(&format!(
            "<tr><td><code>time</code></td><td>{time_vr}</td><td>Float64</td><td>independent</td><td>continuous</td><td></td><td>Time</td><td>s</td><td></td><td>Simulation time</td></tr>\n"
        ));
    }
    for v in &md.variables {
        let t = type_name(version, v.var_type);
        let ty = match (&v.min, &v.max) {
            (Some(lo), Some(hi)) => format!("{t} {lo}..{hi}"),
            (Some(lo), None) => format!("{t} ≥ {lo}"),
            (None, Some(hi)) => format!("{t} ≤ {hi}"),
            (None, None) => t.to_string(),
        };
        rows.push_str(&variable_row(md, v, &ty));
    }
    if version == FmiVersion::Fmi3 {
        for v in &md.fmi3_variables {
            let ty = match (&v.dimension, &v.min, &v.max) {
                (Some(d), _, _) => format!("{}[{d}]", v.tag),
                (None, Some(lo), Some(hi)) => format!("{} {lo}..{hi}", v.tag),
                (None, Some(lo), None) => format!("{} ≥ {lo}", v.tag),
                (None, None, Some(hi)) => format!("{} ≤ {hi}", v.tag),
                (None, None, None) => v.tag.clone(),
            };
            let row = crate::Variable {
                name: v.name.clone(),
                value_reference: v.value_reference,
                var_type: VarType::Real,
                causality: v.causality,
                variability: v.variability,
                start: v.start.clone(),
                unit: v.unit.clone(),
                quantity: v.quantity.clone(),
                display_unit: v.display_unit.clone(),
                declared_type: None,
                min: None,
                max: None,
                nominal: None,
                derivative: None,
                description: v.description.clone(),
            };
            rows.push_str(&variable_row(md, &row, &ty));
        }
    }
    let set_debug_logging = match version {
        FmiVersion::Fmi2 => "fmi2SetDebugLogging",
        FmiVersion::Fmi3 => "fmi3SetDebugLogging",
    };
    let mut categories = format!(
        "<h2>Log categories</h2>\n<p>Warnings and errors are logged from the start. \
<code>loggingOn = true</code> at instantiation (fmpy: <code>debug_logging=True</code>) turns on \
every other category except the per-call trace <code>logCalls</code>, which is on only once \
<code>{set_debug_logging}</code> names it, or names no category (all of them). The FMI standard \
leaves which categories <code>loggingOn</code> enables to the FMU; a line for every call (one a \
step) would bury the design and warning messages. <code>{set_debug_logging}</code> with \
categories enables exactly those.</p>\n<table><tr><th>category</th><th>shows</th></tr>\n"
    );
    for (name, d) in md.log_categories.iter().zip(&md.log_category_descriptions) {
        categories.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td></tr>\n",
            escape(name),
            escape(d)
        ));
    }
    categories.push_str("</table>\n");
    let int = type_name(version, VarType::Integer);
    let mut enums = String::new();
    for sel in md.selectors.values() {
        enums.push_str(&format!(
            "<h3>Values of <code>{}</code> ({int})</h3><ul>\n",
            escape(&sel.variable)
        ));
        for (item, value, d) in &sel.items {
            enums.push_str(&format!(
                "<li><code>{}</code> = {value}: {}</li>\n",
                escape(item),
                escape(d)
            ));
        }
        enums.push_str("</ul>\n");
    }
    // The generated parts quote the description's texts, written in FMI 2.0 names.
    let names = |text: String| match version {
        FmiVersion::Fmi2 => text,
        FmiVersion::Fmi3 => fmi3_names(&text),
    };
    let (rows, categories, enums) = (names(rows), names(categories), names(enums));
    let (lead, quick, details) = split_fragment(fragment);
    let (lead, details) = match version {
        FmiVersion::Fmi2 => (lead, details),
        FmiVersion::Fmi3 => (fmi3_names(&lead), fmi3_fragment(&details)),
    };
    let (me2, me3) = match md.model_exchange {
        true => (" and model exchange", " and Model Exchange"),
        false => ("", ""),
    };
    let (standard, usage) = match version {
        FmiVersion::Fmi2 => (format!("FMI 2.0 co-simulation{me2}, GUID <code>{}</code>; the FMI 3.0 FMU of the same model is <code>fmi3/{}.fmu</code>.", crate::fmi2_guid(xml), escape(&md.model_identifier)), String::new()),
        FmiVersion::Fmi3 => (
            format!("FMI 3.0 Co-Simulation{me3}, instantiationToken <code>{}</code>; with FMI 3.0 block ports where the variables show arrays.", crate::instantiation_token(xml)),
            fmi3_usage(md, time_vr),
        ),
    };
    let ports = if figures.ports {
        format!(
            "<img class=\"ports\" src=\"ports.png\" alt=\"{} with its inputs (left) and outputs (right)\">\n",
            escape(&md.model_name)
        )
    } else {
        String::new()
    };
    let quick = if quick.is_empty() {
        String::new()
    } else {
        format!("<h2>Quick start</h2>\n<p>With fmpy, in the folder of the .fmu:</p>\n{quick}\n")
    };
    let lead = if lead.is_empty() {
        format!("<p class=\"lead\">{}</p>", escape(&md.description))
    } else {
        lead
    };
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\"><title>{name}</title>\n\
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}}table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 6px;vertical-align:top}}\
.lead{{font-size:1.15em}}img{{max-width:100%}}img.ports{{display:block;max-height:13em}}pre{{background:#f4f4f4;padding:.5em;overflow-x:auto}}\
.wide{{overflow-x:auto}}figure{{margin:1em 0}}figcaption{{font-size:.95em;color:#333}}</style></head>\n\
<body><h1>{name}</h1>\n<div class=\"first\">\n{lead}\n{ports}{quick}</div>\n<p>{standard}</p>\n\
{parameters}{figures}{usage}<h2>Details</h2>\n{details}\n{platforms}{categories}\
<h2>Variables</h2>\n<div class=\"wide\"><table><tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>quantity</th><th>unit</th><th>display unit</th><th>description</th></tr>\n{rows}</table></div>\n{enums}</body></html>\n",
        name = escape(&md.model_name),
        parameters = names(parameter_table(version, md)),
        figures = figures_html(figures),
        platforms = platforms_html(version, &md.model_identifier, platforms),
    )
}

/// The binaries the archive carries, one line each.
fn platforms_html(version: FmiVersion, id: &str, platforms: &[Platform]) -> String {
    let mut out = String::from("<h2>Platforms</h2>\n<ul>\n");
    for p in platforms {
        out.push_str(&format!(
            "<li>{}: <code>{}</code></li>\n",
            p.description(),
            p.archive_path(version, id)
        ));
    }
    out.push_str(
        "</ul>\n<p>One source, the same results on each (bit for bit, or the difference \
stated in the project's documentation (Platforms), with its cause). No macOS binary: there is no Apple linker or \
SDK to build one with where these are built.</p>\n",
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn page(version: FmiVersion) -> String {
        let xml = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../modelDescription/DeltaSigmaModulator.xml"
        ))
        .unwrap();
        let md = crate::parse(&xml).unwrap();
        index_html(version, &md, &xml, "", &Platform::ALL, &Figures::default())
    }

    #[test]
    fn the_fmi3_table_shows_the_range_of_samples_per_step() {
        let html = page(FmiVersion::Fmi3);
        let row = html
            .lines()
            .find(|l| l.contains("<code>samples_per_step</code>"))
            .unwrap();
        assert!(row.contains("<td>UInt64 1..1000000</td>"), "{row}");
    }

    #[test]
    fn the_variable_table_shows_each_stated_bound() {
        for (v, int, real) in [
            (FmiVersion::Fmi2, "Integer", "Real"),
            (FmiVersion::Fmi3, "Int32", "Float64"),
        ] {
            let page = page(v);
            let html = &page[page.find("<h2>Variables</h2>").unwrap()..];
            // min and max: a range; max only: ≤; min only: ≥.
            let row = |name: &str| {
                let start = html.find(&format!("<tr><td><code>{name}</code>")).unwrap();
                html[start..].lines().next().unwrap().to_string()
            };
            for (name, ty) in [
                ("order", format!("{int} 1..8")),
                ("fs", format!("{real} ≤ 1e10")),
                ("eval_frequency", format!("{real} ≥ 0")),
                ("v_ref", real.to_string()),
            ] {
                let r = row(name);
                assert!(r.contains(&format!("<td>{ty}</td>")), "{r}");
            }
        }
    }

    #[test]
    fn the_variable_table_shows_quantity_unit_and_display_unit() {
        let xml = crate::source_xml("InductionMotor");
        let md = crate::parse(&xml).unwrap();
        for v in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let page = index_html(v, &md, &xml, "", &Platform::ALL, &Figures::default());
            let html = &page[page.find("<h2>Variables</h2>").unwrap()..];
            assert!(html.contains("<th>quantity</th><th>unit</th><th>display unit</th>"));
            let row = |name: &str| {
                let start = html.find(&format!("<tr><td><code>{name}</code>")).unwrap();
                html[start..].lines().next().unwrap().to_string()
            };
            let cells = [
                ("w_m", "<td>AngularVelocity</td><td>rad/s</td><td>rpm (1 rad/s = 9.549296585513721 rpm)</td>"),
                ("start_phase", "<td>Angle</td><td>rad</td><td>deg (1 rad = 57.29577951308232 deg)</td>"),
                ("slip_actual", "<td>Slip</td><td>1</td><td>% (1 = 100 %)</td>"),
                ("torque", "<td>Torque</td><td>N.m</td><td></td>"),
            ];
            for (name, cells) in cells {
                assert!(row(name).contains(cells), "{v:?}: {}", row(name));
            }
            let block =
                html.contains("<td>Slip</td><td>1</td><td>% (1 = 100 %)</td><td>Slip (from");
            assert_eq!(block, v == FmiVersion::Fmi3, "slip_block");
        }
    }

    #[test]
    fn fmi3_pages_keep_no_fmi2_interface_example() {
        let fragment = "<p>a</p>\n<pre>\nfrom fmpy import simulate_fmu\n</pre>\n<p>b</p>\n<pre>\nfrom fmpy.fmi2 import FMU2Slave\n</pre>\n<p>c</p>";
        let out = fmi3_fragment(fragment);
        assert!(out.contains("<pre>\nfrom fmpy import simulate_fmu\n</pre>"));
        assert_eq!(out.matches("<pre>").count(), 1);
        assert!(!out.contains("fmpy.fmi2"));
        assert!(
            out.contains("FMU3Slave") && out.starts_with("<p>a</p>") && out.ends_with("<p>c</p>")
        );
        assert_eq!(fmi3_fragment("<p>no example</p>"), "<p>no example</p>");
    }

    #[test]
    fn the_log_categories_are_listed_with_what_each_shows() {
        for v in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let html = page(v);
            assert!(html.contains("<h2>Log categories</h2>"));
            for c in ["logStatusWarning", "logStatusError", "logInfo", "logCalls"] {
                assert!(
                    html.contains(&format!("<tr><td><code>{c}</code></td><td>")),
                    "{v:?} {c}"
                );
            }
            let set = if v == FmiVersion::Fmi2 {
                "fmi2SetDebugLogging"
            } else {
                "fmi3SetDebugLogging"
            };
            assert!(html.contains(&format!("once <code>{set}</code> names it")));
        }
    }

    /// The first screen: the lead, the ports image, the standard and the quick start (the
    /// hand-written part's first example, moved, not copied), before the parameter table; the
    /// figures with their captions; the FMI 3.0 page in FMI 3.0 names.
    #[test]
    fn the_page_opens_with_what_it_is_its_ports_and_a_quick_start() {
        let xml = crate::source_xml("PwmModulator");
        let md = crate::parse(&xml).unwrap();
        let fragment = "<h2>Model</h2>\n<p class=\"lead\">A leg. Two sentences.</p>\n<p>fmi2SetReal returns fmi2Error.</p>\n<pre>\nfrom fmpy import simulate_fmu\n</pre>\n<p>more</p>\n<pre>\nsecond\n</pre>";
        let figures = Figures {
            ports: true,
            list: vec![("a.png".into(), "A <caption>".into())],
        };
        for v in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let html = index_html(v, &md, &xml, fragment, &Platform::ALL, &figures);
            let at = |needle: &str| {
                html.find(needle)
                    .unwrap_or_else(|| panic!("{v:?}: {needle}"))
            };
            assert!(at("<p class=\"lead\">A leg.") < at("src=\"ports.png\""));
            assert!(at("src=\"ports.png\"") < at("<h2>Quick start</h2>"));
            assert!(at("<h2>Quick start</h2>") < at("simulate_fmu"));
            assert!(at("simulate_fmu") < at("<h2>Parameters</h2>"));
            assert!(at("<h2>Parameters</h2>") < at("<h2>Figures</h2>"));
            assert!(at("<h2>Figures</h2>") < at("<h2>Details</h2>"));
            assert!(html.contains("<img src=\"a.png\" alt=\"A &lt;caption&gt;\"><figcaption>A &lt;caption&gt;</figcaption>"));
            assert_eq!(
                html.matches("simulate_fmu").count(),
                1 + (v == FmiVersion::Fmi3) as usize
            );
            assert_eq!(html.matches("<p class=\"lead\">").count(), 1);
            let details = &html[at("<h2>Details</h2>")..];
            assert!(details.contains("second") && details.contains("<p>more</p>"));
            if v == FmiVersion::Fmi3 {
                assert!(
                    details.contains("fmi3SetFloat64 returns fmi3Error"),
                    "{details}"
                );
                assert!(
                    !html.contains("fmi2"),
                    "an FMI 2.0 name on the FMI 3.0 page"
                );
            }
        }
    }

    #[test]
    fn the_parameter_table_has_unit_default_domain_and_meaning() {
        let xml = crate::source_xml("InductionMotor");
        let md = crate::parse(&xml).unwrap();
        let html = index_html(
            FmiVersion::Fmi3,
            &md,
            &xml,
            "",
            &Platform::ALL,
            &Figures::default(),
        );
        let table = &html
            [html.find("<h2>Parameters</h2>").unwrap()..html.find("<h2>Details</h2>").unwrap()];
        let row = table
            .lines()
            .find(|l| l.contains("<code>start_phase</code>"))
            .unwrap();
        assert!(row.contains("<td>Float64</td><td>rad, shown in deg (1 rad = 57.29577951308232 deg)</td><td>0</td>"), "{row}");
        // parameters only
        assert!(!table.contains("<code>i_a</code>") && !table.contains("<code>v_a</code>"));
    }
}
