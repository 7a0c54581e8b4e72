//! Packaging of an `.fmu` archive with the `zip` crate, FMI 2.0 or FMI 3.0 layout, from the
//! one source XML and the one shared object (which exports both ABIs).

use fmi_export::FmiVersion;
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// The platform directory under `binaries/` of `version`'s archive.
pub fn platform(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::Fmi2 => "linux64",
        FmiVersion::Fmi3 => "x86_64-linux",
    }
}

/// The packaged `modelDescription.xml` of `version` (GUID substituted).
pub fn model_description(version: FmiVersion, source_xml: &str) -> Result<String, String> {
    Ok(match version {
        FmiVersion::Fmi2 => crate::packaged_xml(source_xml),
        FmiVersion::Fmi3 => crate::fmi3::model_description(source_xml)?.replace(
            crate::GUID_PLACEHOLDER,
            &crate::instantiation_token(source_xml),
        ),
    })
}

/// Writes `out` with `modelDescription.xml`, `binaries/<platform>/<id>.so` and
/// `documentation/index.html`. Entries carry a fixed timestamp so builds are reproducible.
pub fn package(
    version: FmiVersion,
    source_xml: &str,
    doc_fragment: &str,
    shared_object: &Path,
    out: &Path,
) -> Result<(), String> {
    let md = crate::parse(source_xml)?;
    let xml = model_description(version, source_xml)?;
    let so =
        std::fs::read(shared_object).map_err(|e| format!("{}: {e}", shared_object.display()))?;
    let html = crate::doc::index_html(version, &md, source_xml, doc_fragment);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes(), 0o644),
        (
            format!("binaries/{}/{}.so", platform(version), md.model_identifier),
            &so,
            0o755,
        ),
        ("documentation/index.html".into(), html.as_bytes(), 0o644),
    ];
    for (name, data, mode) in entries {
        zip.start_file(name.clone(), opts.unix_permissions(mode))
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(data).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}
