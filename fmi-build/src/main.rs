//! `fmi-build package [--fmi3] [--icons <dir>] [--figures <dir>] [--binary <platform>=<library>]… <ModelIdentifier>
//! <shared object> <out.fmu>`: packages an FMU (FMI 2.0, or FMI 3.0 with `--fmi3`) from
//! `modelDescription/<ModelIdentifier>.xml` and `.html` (paths relative to the workspace), the
//! shared object as the Linux x86-64 binary and each `--binary` (platform by its FMI 3.0 tuple,
//! `x86_64-windows` or `aarch64-linux`) under the folder of that platform. With `--icons`, the directory's `icon.png`
//! becomes the FMI 2.0 `model.png` / the FMI 3.0 `terminalsAndIcons/icon.png`; an FMI 3.0 FMU
//! also gets `modelDescription/<ModelIdentifier>.terminalsAndIcons.xml` if there is one (checked
//! against the description) and the terminal images it names, from the same directory. With
//! `--figures`, the directory's `ports.png` and the figures its `captions.txt` lists go into
//! `documentation/` and onto the page (drive_study.docfigs draws them).
//! `fmi-build describe [--fmi3] <ModelIdentifier>`: prints the modelDescription.xml it packages.

use fmi_export::FmiVersion;

fn usage() -> ! {
    eprintln!(
        "usage: fmi-build package [--fmi3] [--icons <dir>] [--figures <dir>] [--binary <platform>=<library>]... <ModelIdentifier> <shared object> <out.fmu>"
    );
    eprintln!("       fmi-build describe [--fmi3] <ModelIdentifier>");
    std::process::exit(2);
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let version = match args.iter().position(|a| a == "--fmi3") {
        Some(i) => {
            args.remove(i);
            FmiVersion::Fmi3
        }
        None => FmiVersion::Fmi2,
    };
    let icons = match args.iter().position(|a| a == "--icons") {
        Some(i) if i + 1 < args.len() => {
            args.remove(i);
            Some(std::path::PathBuf::from(args.remove(i)))
        }
        Some(_) => usage(),
        None => None,
    };
    let figures = match args.iter().position(|a| a == "--figures") {
        Some(i) if i + 1 < args.len() => {
            args.remove(i);
            Some(std::path::PathBuf::from(args.remove(i)))
        }
        Some(_) => usage(),
        None => None,
    };
    let mut others = Vec::new();
    while let Some(i) = args.iter().position(|a| a == "--binary") {
        if i + 1 >= args.len() {
            usage();
        }
        args.remove(i);
        let spec = args.remove(i);
        let Some((tuple, path)) = spec.split_once('=') else {
            usage()
        };
        match fmi_build::platform::Platform::from_tuple(tuple) {
            Ok(p) => others.push((p, std::path::PathBuf::from(path))),
            Err(e) => {
                eprintln!("fmi-build: --binary: {e}");
                std::process::exit(2);
            }
        }
    }
    let (command, n) = match args.first().map(String::as_str) {
        Some("package") => ("package", 4),
        Some("describe") if icons.is_none() && others.is_empty() => ("describe", 2),
        _ => usage(),
    };
    if args.len() != n {
        usage();
    }
    let root = fmi_build::workspace_root().join("modelDescription");
    let path = |ext: &str| root.join(format!("{}.{ext}", args[1]));
    let read = |ext: &str| {
        std::fs::read_to_string(path(ext)).unwrap_or_else(|e| {
            eprintln!("{}: {e}", path(ext).display());
            std::process::exit(1)
        })
    };
    let xml = read("xml");
    let result = match command {
        "describe" => fmi_build::package::model_description(version, &xml).map(|x| print!("{x}")),
        _ => {
            let terminals = path("terminalsAndIcons.xml")
                .exists()
                .then(|| read("terminalsAndIcons.xml"));
            let graphics = fmi_build::package::Graphics {
                icons: icons.as_deref(),
                terminals_xml: terminals.as_deref(),
                figures: figures.as_deref(),
            };
            let native = (fmi_build::platform::Platform::X86_64Linux, args[2].as_ref());
            let binaries: Vec<fmi_build::package::Binary> = std::iter::once(native)
                .chain(others.iter().map(|(p, path)| (*p, path.as_path())))
                .collect();
            fmi_build::package::package(
                version,
                &xml,
                &read("html"),
                &binaries,
                &graphics,
                args[3].as_ref(),
            )
            .map(|()| println!("{}", args[3]))
        }
    };
    if let Err(e) = result {
        eprintln!("fmi-build: {e}");
        std::process::exit(1);
    }
}
