//! Packaging of an `.fmu` archive with the `zip` crate (FMI 2.0 layout).

use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// Writes `out` with `modelDescription.xml` (GUID substituted), `binaries/linux64/<id>.so`
/// and `documentation/index.html`. Entries carry a fixed timestamp so builds are reproducible.
pub fn package_fmu(source_xml: &str, doc_fragment: &str, shared_object: &Path, out: &Path) -> Result<(), String> {
    let md = crate::parse(source_xml)?;
    let so = std::fs::read(shared_object).map_err(|e| format!("{}: {e}", shared_object.display()))?;
    let html = crate::doc::index_html(&md, source_xml, doc_fragment);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let xml = crate::packaged_xml(source_xml);
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes(), 0o644),
        (format!("binaries/linux64/{}.so", md.model_identifier), &so, 0o755),
        ("documentation/index.html".into(), html.as_bytes(), 0o644),
    ];
    for (name, data, mode) in entries {
        zip.start_file(name.clone(), opts.unix_permissions(mode)).map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(data).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}
