//! Packaging of an `.fmu` archive with the `zip` crate, FMI 2.0 or FMI 3.0 layout, from the
//! one source XML and one shared library per platform (each exports both ABIs).

use crate::platform::Platform;
use fmi_export::FmiVersion;
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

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

/// The optional icon and terminals of an FMU: `icons`, a directory with `icon.png` and the
/// terminal images (drive_study.icons writes `target/icons/<Model>/`), and `terminals_xml`, the
/// FMU's terminalsAndIcons.xml source (`modelDescription/<Model>.terminalsAndIcons.xml`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Graphics<'a> {
    pub icons: Option<&'a Path>,
    pub terminals_xml: Option<&'a str>,
    /// The page's figures (drive_study.docfigs writes `target/docfigs/<Model>/`): `ports.png`
    /// and the figures that `captions.txt` lists, one `file<TAB>caption` line each.
    pub figures: Option<&'a Path>,
}

/// Archive entries: (path in the archive, contents).
pub type Entries = Vec<(String, Vec<u8>)>;

/// The figures of `dir` ([`Graphics::figures`]) as the page lists them, and their archive
/// entries under `documentation/`.
pub fn figure_entries(dir: Option<&Path>) -> Result<(crate::doc::Figures, Entries), String> {
    let mut figures = crate::doc::Figures::default();
    let mut entries = Vec::new();
    let Some(dir) = dir else {
        return Ok((figures, entries));
    };
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))
    };
    let ports = dir.join("ports.png");
    if ports.exists() {
        entries.push(("documentation/ports.png".to_string(), read("ports.png")?));
        figures.ports = true;
    }
    let captions = String::from_utf8(read("captions.txt")?)
        .map_err(|_| format!("{}: not UTF-8", dir.join("captions.txt").display()))?;
    for line in captions.lines().filter(|l| !l.trim().is_empty()) {
        let (file, caption) = line
            .split_once('\t')
            .ok_or_else(|| format!("captions.txt: {line:?}: no tab between file and caption"))?;
        if !file.ends_with(".png") || file.contains('/') || file == "ports.png" {
            return Err(format!(
                "captions.txt: {file:?}: a .png beside it, not ports.png"
            ));
        }
        entries.push((format!("documentation/{file}"), read(file)?));
        figures.list.push((file.to_string(), caption.to_string()));
    }
    Ok((figures, entries))
}

/// The archive entries `graphics` adds to `version`'s FMU: FMI 2.0 `model.png` (the icon);
/// FMI 3.0 `terminalsAndIcons/icon.png`, `terminalsAndIcons/terminalsAndIcons.xml` (checked
/// against `md` by [`crate::terminals::check`]) and the `<iconBaseName>.png` it names. The
/// terminals stay out of the FMI 2.0 archive: they name the FMI-3-only block ports.
pub fn graphics_entries(
    version: FmiVersion,
    md: &crate::ModelDescription,
    graphics: &Graphics,
) -> Result<Vec<(String, Vec<u8>)>, String> {
    let png = |base: &str| -> Result<Vec<u8>, String> {
        let dir = graphics
            .icons
            .ok_or_else(|| format!("{base}.png needed, but no icon directory (--icons) given"))?;
        crate::terminals::read_png(&dir.join(format!("{base}.png")))
    };
    let mut out = Vec::new();
    match version {
        FmiVersion::Fmi2 => {
            if graphics.icons.is_some() {
                out.push(("model.png".to_string(), png("icon")?));
            }
        }
        FmiVersion::Fmi3 => {
            let checked = match graphics.terminals_xml {
                Some(xml) => Some(
                    crate::terminals::check(xml, md)
                        .map_err(|e| format!("terminalsAndIcons.xml: {e}"))?,
                ),
                None => None,
            };
            if graphics.icons.is_some() || checked.as_ref().is_some_and(|t| t.icon) {
                out.push(("terminalsAndIcons/icon.png".to_string(), png("icon")?));
            }
            if let (Some(xml), Some(t)) = (graphics.terminals_xml, checked) {
                out.push((
                    crate::terminals::ARCHIVE_PATH.to_string(),
                    xml.as_bytes().to_vec(),
                ));
                for base in &t.icon_base_names {
                    out.push((format!("terminalsAndIcons/{base}.png"), png(base)?));
                }
            }
        }
    }
    Ok(out)
}

/// One binary of the archive: the platform and the shared library built for it.
pub type Binary<'a> = (Platform, &'a Path);

/// Writes `out` with `modelDescription.xml`, `binaries/<platform>/<id>.<so|dll>` for each of
/// `binaries` (one per platform, at least one), `documentation/index.html` and the entries of
/// `graphics` ([`graphics_entries`]). Entries carry a fixed timestamp so builds are
/// reproducible.
pub fn package(
    version: FmiVersion,
    source_xml: &str,
    doc_fragment: &str,
    binaries: &[Binary],
    graphics: &Graphics,
    out: &Path,
) -> Result<(), String> {
    let md = crate::parse(source_xml)?;
    let platforms: Vec<Platform> = binaries.iter().map(|b| b.0).collect();
    if platforms.is_empty() {
        return Err("no binary to package".into());
    }
    if let Some(p) = (1..platforms.len()).find_map(|i| {
        platforms[..i]
            .contains(&platforms[i])
            .then_some(platforms[i])
    }) {
        return Err(format!("two binaries for {}", p.tuple()));
    }
    let extra = graphics_entries(version, &md, graphics)?;
    let xml = model_description(version, source_xml)?;
    let mut libraries = Vec::new();
    for (platform, path) in binaries {
        let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        libraries.push((platform.archive_path(version, &md.model_identifier), data));
    }
    let (figures, figure_files) = figure_entries(graphics.figures)?;
    let html = crate::doc::index_html(version, &md, source_xml, doc_fragment, &platforms, &figures);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let entries: Vec<(String, &[u8], u32)> =
        std::iter::once(("modelDescription.xml".into(), xml.as_bytes(), 0o644))
            .chain(libraries.iter().map(|(n, d)| (n.clone(), &d[..], 0o755)))
            .chain(std::iter::once((
                "documentation/index.html".into(),
                html.as_bytes(),
                0o644,
            )))
            .chain(extra.iter().map(|(n, d)| (n.clone(), &d[..], 0o644)))
            .chain(figure_files.iter().map(|(n, d)| (n.clone(), &d[..], 0o644)))
            .collect();
    for (name, data, mode) in entries {
        zip.start_file(name.clone(), opts.unix_permissions(mode))
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(data).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terminals::PNG_1X1;
    use std::io::Read;

    /// A scratch directory with icon.png, input.png and output.png.
    fn icons(tag: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("fmi-build-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["icon", "input", "output"] {
            std::fs::write(dir.join(format!("{f}.png")), PNG_1X1).unwrap();
        }
        dir
    }

    fn terminals_source(model: &str) -> String {
        std::fs::read_to_string(
            crate::workspace_root()
                .join("modelDescription")
                .join(format!("{model}.terminalsAndIcons.xml")),
        )
        .unwrap()
    }

    fn names(entries: &[(String, Vec<u8>)]) -> Vec<&str> {
        entries.iter().map(|(n, _)| n.as_str()).collect()
    }

    #[test]
    fn graphics_go_where_each_version_looks_for_them() {
        let dir = icons("entries");
        let md = crate::parse(&crate::source_xml("InductionMotor")).unwrap();
        let xml = terminals_source("InductionMotor");
        let g = Graphics {
            icons: Some(&dir),
            terminals_xml: Some(&xml),
            ..Default::default()
        };
        let fmi2 = graphics_entries(FmiVersion::Fmi2, &md, &g).unwrap();
        assert_eq!(names(&fmi2), ["model.png"]);
        let fmi3 = graphics_entries(FmiVersion::Fmi3, &md, &g).unwrap();
        assert_eq!(
            names(&fmi3),
            [
                "terminalsAndIcons/icon.png",
                "terminalsAndIcons/terminalsAndIcons.xml",
                "terminalsAndIcons/input.png",
                "terminalsAndIcons/output.png"
            ]
        );
        assert_eq!(fmi3[1].1, xml.as_bytes());
        // nothing given, nothing added
        assert!(
            graphics_entries(FmiVersion::Fmi3, &md, &Graphics::default())
                .unwrap()
                .is_empty()
        );
        // terminals that name images need the directory, and the images in it
        let no_dir = Graphics {
            icons: None,
            terminals_xml: Some(&xml),
            ..Default::default()
        };
        assert!(graphics_entries(FmiVersion::Fmi3, &md, &no_dir)
            .unwrap_err()
            .contains("--icons"));
        std::fs::remove_file(dir.join("output.png")).unwrap();
        assert!(graphics_entries(FmiVersion::Fmi3, &md, &g)
            .unwrap_err()
            .contains("output.png"));
        // terminals that do not fit the description stop the packaging
        let drifted = xml.replace("variableName=\"i_c\"", "variableName=\"i_z\"");
        let g = Graphics {
            icons: Some(&dir),
            terminals_xml: Some(&drifted),
            ..Default::default()
        };
        assert!(graphics_entries(FmiVersion::Fmi3, &md, &g)
            .unwrap_err()
            .contains("i_z is no variable"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn packaged_archive_holds_the_graphics() {
        let dir = icons("package");
        let so = dir.join("fake.so");
        std::fs::write(&so, b"not a library").unwrap();
        let xml = terminals_source("ThreePhaseSource");
        let g = Graphics {
            icons: Some(&dir),
            terminals_xml: Some(&xml),
            ..Default::default()
        };
        let source = crate::source_xml("ThreePhaseSource");
        let out = dir.join("out.fmu");
        let native = [(Platform::X86_64Linux, so.as_path())];
        package(FmiVersion::Fmi3, &source, "", &native, &g, &out).unwrap();
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
        let mut text = String::new();
        zip.by_name(crate::terminals::ARCHIVE_PATH)
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        assert_eq!(text, xml);
        let mut icon = Vec::new();
        zip.by_name("terminalsAndIcons/icon.png")
            .unwrap()
            .read_to_end(&mut icon)
            .unwrap();
        assert_eq!(icon, PNG_1X1);
        assert!(zip.by_name("modelDescription.xml").is_ok());
        package(FmiVersion::Fmi2, &source, "", &native, &g, &out).unwrap();
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
        assert!(zip.by_name("model.png").is_ok());
        assert!(zip.by_name(crate::terminals::ARCHIVE_PATH).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn each_platform_binary_goes_to_its_folder_and_the_page_lists_them() {
        let dir = icons("platforms");
        let (so, dll) = (dir.join("a.so"), dir.join("a.dll"));
        std::fs::write(&so, b"linux").unwrap();
        std::fs::write(&dll, b"windows").unwrap();
        let source = crate::source_xml("ThreePhaseSource");
        let out = dir.join("out.fmu");
        let all = [
            (Platform::X86_64Linux, so.as_path()),
            (Platform::X86_64Windows, dll.as_path()),
            (Platform::Aarch64Linux, so.as_path()),
        ];
        for (version, win) in [
            (FmiVersion::Fmi2, "binaries/win64/ThreePhaseSource.dll"),
            (
                FmiVersion::Fmi3,
                "binaries/x86_64-windows/ThreePhaseSource.dll",
            ),
        ] {
            package(version, &source, "", &all, &Graphics::default(), &out).unwrap();
            let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
            let mut data = Vec::new();
            zip.by_name(win).unwrap().read_to_end(&mut data).unwrap();
            assert_eq!(data, b"windows");
            assert!(zip
                .by_name("binaries/aarch64-linux/ThreePhaseSource.so")
                .is_ok());
            let mut page = String::new();
            zip.by_name("documentation/index.html")
                .unwrap()
                .read_to_string(&mut page)
                .unwrap();
            assert!(page.contains(win) && page.contains("Windows x64"), "{page}");
        }
        let twice = [all[0], all[0]];
        let e = package(
            FmiVersion::Fmi2,
            &source,
            "",
            &twice,
            &Graphics::default(),
            &out,
        );
        assert_eq!(e.unwrap_err(), "two binaries for x86_64-linux");
        let e = package(
            FmiVersion::Fmi2,
            &source,
            "",
            &[],
            &Graphics::default(),
            &out,
        );
        assert_eq!(e.unwrap_err(), "no binary to package");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A figures directory: ports.png and the captioned figures in the page's order, each into
    /// documentation/; a caption line without its tab, a figure that is not a .png beside it,
    /// or a missing file is an error naming it.
    #[test]
    fn figures_are_read_from_their_captions() {
        let dir = std::env::temp_dir().join(format!("fmi-build-figures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["ports.png", "b.png", "a.png"] {
            std::fs::write(dir.join(f), f.as_bytes()).unwrap();
        }
        std::fs::write(dir.join("captions.txt"), "b.png\tThe b.\na.png\tThe a.\n").unwrap();
        let (figures, entries) = figure_entries(Some(&dir)).unwrap();
        assert!(figures.ports);
        assert_eq!(
            figures.list,
            [
                ("b.png".to_string(), "The b.".to_string()),
                ("a.png".into(), "The a.".into())
            ]
        );
        let names: Vec<&str> = entries.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "documentation/ports.png",
                "documentation/b.png",
                "documentation/a.png"
            ]
        );
        assert_eq!(entries[1].1, b"b.png");
        for (captions, needle) in [
            ("b.png The b.\n", "no tab"),
            ("../x.png\tX\n", "../x.png"),
            ("c.png\tC\n", "c.png"),
        ] {
            std::fs::write(dir.join("captions.txt"), captions).unwrap();
            let e = figure_entries(Some(&dir)).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
        assert_eq!(
            figure_entries(None).unwrap().0,
            crate::doc::Figures::default()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
