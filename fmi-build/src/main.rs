//! `fmi-build package [--fmi3] <ModelIdentifier> <shared object> <out.fmu>`: packages an FMU
//! (FMI 2.0, or FMI 3.0 with `--fmi3`) from `modelDescription/<ModelIdentifier>.xml` and
//! `.html` (paths relative to the workspace).
//! `fmi-build describe [--fmi3] <ModelIdentifier>`: prints the modelDescription.xml it packages.

use fmi_export::FmiVersion;

fn usage() -> ! {
    eprintln!("usage: fmi-build package [--fmi3] <ModelIdentifier> <shared object> <out.fmu>");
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
    let (command, n) = match args.first().map(String::as_str) {
        Some("package") => ("package", 4),
        Some("describe") => ("describe", 2),
        _ => usage(),
    };
    if args.len() != n {
        usage();
    }
    let root = fmi_build::workspace_root().join("modelDescription");
    let read = |ext: &str| {
        let p = root.join(format!("{}.{ext}", args[1]));
        std::fs::read_to_string(&p).unwrap_or_else(|e| {
            eprintln!("{}: {e}", p.display());
            std::process::exit(1)
        })
    };
    let xml = read("xml");
    let result = match command {
        "describe" => fmi_build::package::model_description(version, &xml).map(|x| print!("{x}")),
        _ => fmi_build::package::package(
            version,
            &xml,
            &read("html"),
            args[2].as_ref(),
            args[3].as_ref(),
        )
        .map(|()| println!("{}", args[3])),
    };
    if let Err(e) = result {
        eprintln!("fmi-build: {e}");
        std::process::exit(1);
    }
}
