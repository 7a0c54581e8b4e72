//! `fmi-build package <ModelIdentifier> <shared object> <out.fmu>`: packages an FMU from
//! `modelDescription/<ModelIdentifier>.xml` and `.html` (paths relative to the workspace).

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 || args[1] != "package" {
        eprintln!("usage: fmi-build package <ModelIdentifier> <shared object> <out.fmu>");
        std::process::exit(2);
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("modelDescription");
    let read = |ext: &str| {
        let p = root.join(format!("{}.{ext}", args[2]));
        std::fs::read_to_string(&p).unwrap_or_else(|e| {
            eprintln!("{}: {e}", p.display());
            std::process::exit(1)
        })
    };
    let (xml, doc) = (read("xml"), read("html"));
    if let Err(e) = fmi_build::package::package_fmu(&xml, &doc, args[3].as_ref(), args[4].as_ref()) {
        eprintln!("fmi-build: {e}");
        std::process::exit(1);
    }
    println!("{}", args[4]);
}
