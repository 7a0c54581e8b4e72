//! The FMI 3.0 `terminalsAndIcons/terminalsAndIcons.xml` of an FMU, kept by hand as
//! `modelDescription/<Model>.terminalsAndIcons.xml` and checked here against the model's
//! description when it is packaged, so that terminals and variables cannot drift apart: every
//! `TerminalMemberVariable` names a variable of the FMI 3.0 description whose causality the
//! standard allows for a member (input, output, parameter, calculatedParameter), `memberName`
//! is there and unique where the matching rule (`plug`, `bus`) matches by it, terminal names
//! are unique on each level, and the images it names are collected for the packager. The
//! element order and the attribute types are the schema's (`fmi3TerminalsAndIcons.xsd`), which
//! the tests validate the packaged file against.

use crate::dom::{self, Element};
use crate::ModelDescription;
use std::collections::{BTreeSet, HashSet};

/// The path of the file inside the FMU.
pub const ARCHIVE_PATH: &str = "terminalsAndIcons/terminalsAndIcons.xml";

/// What the packager needs to know of a checked terminalsAndIcons.xml.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TerminalsAndIcons {
    /// `GraphicalRepresentation/Icon` is present: the FMU carries `terminalsAndIcons/icon.png`.
    pub icon: bool,
    /// The `iconBaseName`s of the terminal graphics (each needs `<base>.png`).
    pub icon_base_names: BTreeSet<String>,
    /// Every member as (terminal path `a.b`, variable name), in document order.
    pub members: Vec<(String, String)>,
}

/// The causality of each variable of the FMI 3.0 description by name (`time` included).
fn fmi3_causalities(md: &ModelDescription) -> Vec<(&str, &str)> {
    md.variables
        .iter()
        .map(|v| (v.name.as_str(), v.causality.name()))
        .chain(
            md.fmi3_variables
                .iter()
                .map(|v| (v.name.as_str(), v.causality.name())),
        )
        .chain(std::iter::once(("time", "independent")))
        .collect()
}

fn only_children(el: &Element, allowed: &[&str]) -> Result<(), String> {
    match el
        .children
        .iter()
        .find(|c| !allowed.contains(&c.name.as_str()))
    {
        Some(c) => Err(format!("<{}> inside <{}> is not allowed", c.name, el.name)),
        None => Ok(()),
    }
}

fn number(el: &Element, attr: &str) -> Result<f64, String> {
    el.attr(attr)
        .and_then(|x| x.trim().parse::<f64>().ok())
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("<{}>: {attr} must be a number", el.name))
}

/// A rectangle's four coordinates (`x1`, `y1`, `x2`, `y2`).
fn extent(el: &Element) -> Result<[f64; 4], String> {
    Ok([
        number(el, "x1")?,
        number(el, "y1")?,
        number(el, "x2")?,
        number(el, "y2")?,
    ])
}

/// Checks `xml` against the model description `md` (the FMI 2.0 source with its FMI-3-only
/// section, i.e. the variables of the FMI 3.0 description).
pub fn check(xml: &str, md: &ModelDescription) -> Result<TerminalsAndIcons, String> {
    let root = dom::parse(xml)?;
    if root.name != "fmiTerminalsAndIcons" {
        return Err(format!(
            "root element must be fmiTerminalsAndIcons, got {}",
            root.name
        ));
    }
    // "must match the fmiVersion attribute of element fmiModelDescription" (FMI 3.0, 2.4.9)
    if root.attr("fmiVersion") != Some("3.0") {
        return Err("fmiVersion must be 3.0, the FMI 3.0 description's".into());
    }
    only_children(
        &root,
        &["GraphicalRepresentation", "Terminals", "Annotations"],
    )?;
    let mut out = TerminalsAndIcons::default();
    if let Some(g) = root.child("GraphicalRepresentation") {
        only_children(g, &["CoordinateSystem", "Icon", "Annotations"])?;
        if let Some(cs) = g.child("CoordinateSystem") {
            let [x1, y1, x2, y2] = extent(cs)?;
            if !(x1 < x2 && y1 < y2) {
                return Err("CoordinateSystem: (x1, y1) must be below and left of (x2, y2)".into());
            }
            if number(cs, "suggestedScalingFactorTo_mm")? <= 0.0 {
                return Err("CoordinateSystem: suggestedScalingFactorTo_mm must be > 0".into());
            }
        }
        if let Some(icon) = g.child("Icon") {
            extent(icon)?;
            out.icon = true;
        }
    }
    let vars = fmi3_causalities(md);
    if let Some(ts) = root.child("Terminals") {
        only_children(ts, &["Terminal"])?;
        terminals(ts, "", &vars, &mut out)?;
    }
    Ok(out)
}

/// The `Terminal` children of `parent` (at the path `prefix`), recursively.
fn terminals(
    parent: &Element,
    prefix: &str,
    vars: &[(&str, &str)],
    out: &mut TerminalsAndIcons,
) -> Result<(), String> {
    let mut names = HashSet::new();
    for t in parent.children_named("Terminal") {
        let name = t
            .attr("name")
            .filter(|n| !n.is_empty())
            .ok_or_else(|| format!("a Terminal in `{prefix}` without name"))?;
        let path = if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}.{name}")
        };
        if !names.insert(name) {
            return Err(format!("terminal {path}: name used twice on one level"));
        }
        only_children(
            t,
            &[
                "TerminalMemberVariable",
                "Terminal",
                "TerminalGraphicalRepresentation",
                "Annotations",
            ],
        )
        .map_err(|e| format!("terminal {path}: {e}"))?;
        let rule = t.attr("matchingRule").unwrap_or_default();
        let by_name = match rule {
            "plug" | "bus" => true,
            "sequence" => false,
            other => {
                return Err(format!(
                    "terminal {path}: matchingRule \"{other}\" is none of plug, bus, sequence"
                ))
            }
        };
        let mut members = HashSet::new();
        for m in t.children_named("TerminalMemberVariable") {
            let var = m
                .attr("variableName")
                .ok_or_else(|| format!("terminal {path}: a member without variableName"))?;
            let kind = m.attr("variableKind").unwrap_or_default();
            if !matches!(kind, "signal" | "inflow" | "outflow") {
                return Err(format!(
                    "terminal {path}, {var}: variableKind \"{kind}\" is none of signal, inflow, outflow"
                ));
            }
            let causality = vars
                .iter()
                .find(|(n, _)| *n == var)
                .map(|(_, c)| *c)
                .ok_or_else(|| {
                    format!("terminal {path}: {var} is no variable of the FMI 3.0 description")
                })?;
            if !matches!(
                causality,
                "input" | "output" | "parameter" | "calculatedParameter"
            ) {
                return Err(format!(
                    "terminal {path}: {var} has causality {causality}; a member must be an input, output, parameter or calculatedParameter"
                ));
            }
            match m.attr("memberName") {
                Some(mn) if !members.insert(mn) => {
                    return Err(format!(
                        "terminal {path}: memberName {mn} used twice"
                    ))
                }
                None if by_name => {
                    return Err(format!(
                        "terminal {path}, {var}: matchingRule {rule} matches by memberName, which is missing"
                    ))
                }
                _ => {}
            }
            out.members.push((path.clone(), var.to_string()));
        }
        if let Some(g) = t.child("TerminalGraphicalRepresentation") {
            extent(g).map_err(|e| format!("terminal {path}: {e}"))?;
            let base = g.attr("iconBaseName").unwrap_or_default();
            // a relative URI inside terminalsAndIcons/, not going up; the packager adds `.png`
            if base.is_empty()
                || base.starts_with('/')
                || base.contains('\\')
                || base.contains(':')
                || base
                    .split('/')
                    .any(|s| s == ".." || s == "." || s.is_empty())
            {
                return Err(format!(
                    "terminal {path}: iconBaseName \"{base}\" must be a relative path inside terminalsAndIcons/"
                ));
            }
            out.icon_base_names.insert(base.to_string());
        }
        terminals(t, &path, vars, out)?;
    }
    Ok(())
}

/// Width and height of a PNG image from its signature and IHDR chunk; an error if `data` is
/// not a PNG.
pub fn png_size(data: &[u8]) -> Result<(u32, u32), String> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    if data.len() < 24 || &data[..8] != SIGNATURE || &data[12..16] != b"IHDR" {
        return Err("not a PNG image (signature or IHDR missing)".into());
    }
    let be = |i: usize| u32::from_be_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    Ok((be(16), be(20)))
}

/// Reads `path` and checks that it is a PNG of a sane size for an icon (1 to 1024 pixels a side).
pub fn read_png(path: &std::path::Path) -> Result<Vec<u8>, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (w, h) = png_size(&data).map_err(|e| format!("{}: {e}", path.display()))?;
    if !(1..=1024).contains(&w) || !(1..=1024).contains(&h) {
        return Err(format!(
            "{}: {w}x{h} pixels, an icon has 1 to 1024 a side",
            path.display()
        ));
    }
    Ok(data)
}

#[cfg(test)]
/// A 1x1 PNG (RGBA, transparent).
pub(crate) const PNG_1X1: &[u8] = b"\x89PNG\x0d\x0a\x1a\x0a\x00\x00\x00\x0dIHDR\x00\x00\x00\x01\x00\x00\x00\x01\x08\x06\x00\x00\x00\x1f\x15\xc4\x89\x00\x00\x00\x0bIDATx\x9cc`\x00\x02\x00\x00\x05\x00\x01z^\xab?\x00\x00\x00\x00IEND\xaeB`\x82";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{fmus, parse, source_xml, workspace_root};

    fn source(model: &str) -> String {
        let p = workspace_root()
            .join("modelDescription")
            .join(format!("{model}.terminalsAndIcons.xml"));
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    /// A minimal file around `terminals`, checked against the motor's description.
    fn motor(terminals: &str) -> Result<TerminalsAndIcons, String> {
        let xml = format!(
            r#"<fmiTerminalsAndIcons fmiVersion="3.0"><Terminals>{terminals}</Terminals></fmiTerminalsAndIcons>"#
        );
        check(&xml, &parse(&source_xml("InductionMotor")).unwrap())
    }

    fn member(var: &str, name: &str) -> String {
        format!(
            r#"<TerminalMemberVariable variableName="{var}" memberName="{name}" variableKind="signal"/>"#
        )
    }

    #[test]
    fn every_fmus_terminals_check_against_its_description() {
        for fmu in fmus() {
            let md = parse(&source_xml(&fmu.model)).unwrap();
            let t =
                check(&source(&fmu.model), &md).unwrap_or_else(|e| panic!("{}: {e}", fmu.model));
            assert!(t.icon, "{}", fmu.model);
            // inputs are drawn with input.png, outputs with output.png (the source has no inputs)
            let drawn = BTreeSet::from(["input".to_string(), "output".to_string()]);
            assert!(t.icon_base_names.is_subset(&drawn) && t.icon_base_names.contains("output"));
            assert!(!t.members.is_empty());
        }
        let t = check(
            &source("InductionMotor"),
            &parse(&source_xml("InductionMotor")).unwrap(),
        )
        .unwrap();
        for (path, var) in [
            ("v_abc", "v_a"),
            ("v_abc.c", "v_c"),
            ("i_abc", "i_b"),
            ("v_abc_block", "v_a_block"),
        ] {
            assert!(
                t.members.contains(&(path.to_string(), var.to_string())),
                "{path} {var}"
            );
        }
    }

    #[test]
    fn members_must_be_variables_of_the_fmi3_description_with_a_port_causality() {
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="plug">{}</Terminal>"#,
            member("v_a", "a")
        ))
        .is_ok());
        // an FMI-3-only block port and a parameter are members too
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="bus">{}{}</Terminal>"#,
            member("v_a_block", "a"),
            member("Rs", "Rs")
        ))
        .is_ok());
        let unknown = motor(&format!(
            r#"<Terminal name="t" matchingRule="plug">{}</Terminal>"#,
            member("v_d", "d")
        ));
        assert!(unknown.unwrap_err().contains("v_d is no variable"));
        for var in ["time", "samples_per_step"] {
            let e = motor(&format!(
                r#"<Terminal name="t" matchingRule="plug">{}</Terminal>"#,
                member(var, "x")
            ))
            .unwrap_err();
            assert!(e.contains("has causality"), "{var}: {e}");
        }
        let nested = motor(&format!(
            r#"<Terminal name="t" matchingRule="plug"><Terminal name="u" matchingRule="plug">{}</Terminal></Terminal>"#,
            member("nope", "v")
        ));
        assert!(nested.unwrap_err().contains("terminal t.u: nope"));
    }

    #[test]
    fn names_rules_and_kinds_are_checked() {
        let twice = format!(
            r#"<Terminal name="t" matchingRule="plug">{}</Terminal><Terminal name="t" matchingRule="plug">{}</Terminal>"#,
            member("v_a", "a"),
            member("v_b", "a")
        );
        assert!(motor(&twice).unwrap_err().contains("name used twice"));
        // the same name on different levels is fine
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="plug"><Terminal name="t" matchingRule="plug">{}</Terminal></Terminal>"#,
            member("v_a", "v")
        ))
        .is_ok());
        let same_member = format!(
            r#"<Terminal name="t" matchingRule="bus">{}{}</Terminal>"#,
            member("v_a", "a"),
            member("v_b", "a")
        );
        assert!(motor(&same_member)
            .unwrap_err()
            .contains("memberName a used twice"));
        let nameless = r#"<TerminalMemberVariable variableName="v_a" variableKind="signal"/>"#;
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="plug">{nameless}</Terminal>"#
        ))
        .unwrap_err()
        .contains("matches by memberName"));
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="sequence">{nameless}</Terminal>"#
        ))
        .is_ok());
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="plugs">{}</Terminal>"#,
            member("v_a", "a")
        ))
        .unwrap_err()
        .contains("none of plug, bus, sequence"));
        let kind = r#"<TerminalMemberVariable variableName="v_a" memberName="a" variableKind="potential"/>"#;
        assert!(motor(&format!(
            r#"<Terminal name="t" matchingRule="plug">{kind}</Terminal>"#
        ))
        .unwrap_err()
        .contains("variableKind"));
    }

    #[test]
    fn graphics_are_collected_and_checked() {
        let g = |base: &str| {
            format!(
                r#"<Terminal name="t" matchingRule="plug">{}<TerminalGraphicalRepresentation x1="-120" y1="-10" x2="-100" y2="10" iconBaseName="{base}"/></Terminal>"#,
                member("v_a", "a")
            )
        };
        assert_eq!(
            motor(&g("sym/input")).unwrap().icon_base_names,
            BTreeSet::from(["sym/input".to_string()])
        );
        for bad in ["../input", "/abs", "", "a//b", "c:x"] {
            assert!(
                motor(&g(bad)).unwrap_err().contains("iconBaseName"),
                "{bad}"
            );
        }
        let md = parse(&source_xml("InductionMotor")).unwrap();
        let doc = |inner: &str, version: &str| {
            format!(
                r#"<fmiTerminalsAndIcons fmiVersion="{version}">{inner}</fmiTerminalsAndIcons>"#
            )
        };
        let cs = r#"<GraphicalRepresentation><CoordinateSystem x1="-100" y1="-100" x2="100" y2="100" suggestedScalingFactorTo_mm="0.1"/></GraphicalRepresentation>"#;
        assert!(!check(&doc(cs, "3.0"), &md).unwrap().icon);
        assert!(
            check(&doc(&cs.replace("x2=\"100\"", "x2=\"-200\""), "3.0"), &md)
                .unwrap_err()
                .contains("below and left")
        );
        assert!(check(&doc(cs, "2.0"), &md)
            .unwrap_err()
            .contains("fmiVersion"));
        assert!(check(&doc("<Icons/>", "3.0"), &md)
            .unwrap_err()
            .contains("<Icons>"));
    }

    #[test]
    fn png_sizes_are_read_and_non_pngs_refused() {
        assert_eq!(png_size(PNG_1X1), Ok((1, 1)));
        assert!(png_size(&PNG_1X1[..20]).is_err());
        assert!(png_size(b"GIF89a\x01\0\x01\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0").is_err());
        let dir = std::env::temp_dir().join(format!("fmi-build-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut huge = PNG_1X1.to_vec();
        huge[16..20].copy_from_slice(&4096u32.to_be_bytes());
        std::fs::write(dir.join("huge.png"), &huge).unwrap();
        assert!(read_png(&dir.join("huge.png"))
            .unwrap_err()
            .contains("4096x1"));
        std::fs::write(dir.join("ok.png"), PNG_1X1).unwrap();
        assert_eq!(read_png(&dir.join("ok.png")).unwrap(), PNG_1X1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
