//! The platforms an FMU carries a binary for, and their names in each FMI version's archive.

use fmi_export::FmiVersion;

/// A platform with a binary under `binaries/<dir>/` of the archive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Platform {
    X86_64Linux,
    X86_64Windows,
    Aarch64Linux,
}

impl Platform {
    pub const ALL: [Platform; 3] = [
        Platform::X86_64Linux,
        Platform::X86_64Windows,
        Platform::Aarch64Linux,
    ];

    /// The FMI 3.0 platform tuple, the name the command line uses for every version.
    pub fn tuple(self) -> &'static str {
        match self {
            Platform::X86_64Linux => "x86_64-linux",
            Platform::X86_64Windows => "x86_64-windows",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    /// The folder under `binaries/`. FMI 2.0 names only x86 platforms (`linux64`, `win64`, …)
    /// and, since 2.0.4, takes FMI 3.0's platform tuple for any other, so 64-bit ARM Linux is
    /// `aarch64-linux` in both versions.
    pub fn dir(self, version: FmiVersion) -> &'static str {
        match (version, self) {
            (FmiVersion::Fmi2, Platform::X86_64Linux) => "linux64",
            (FmiVersion::Fmi2, Platform::X86_64Windows) => "win64",
            _ => self.tuple(),
        }
    }

    /// The file name extension of a shared library there.
    pub fn library_extension(self) -> &'static str {
        match self {
            Platform::X86_64Windows => "dll",
            Platform::X86_64Linux | Platform::Aarch64Linux => "so",
        }
    }

    /// The Rust target triple that builds the binary.
    pub fn rust_target(self) -> &'static str {
        match self {
            Platform::X86_64Linux => "x86_64-unknown-linux-gnu",
            Platform::X86_64Windows => "x86_64-pc-windows-gnu",
            Platform::Aarch64Linux => "aarch64-unknown-linux-gnu",
        }
    }

    /// The archive path of model `id`'s binary.
    pub fn archive_path(self, version: FmiVersion, id: &str) -> String {
        format!(
            "binaries/{}/{id}.{}",
            self.dir(version),
            self.library_extension()
        )
    }

    /// The platform named by its FMI 3.0 tuple.
    pub fn from_tuple(tuple: &str) -> Result<Platform, String> {
        Platform::ALL
            .into_iter()
            .find(|p| p.tuple() == tuple)
            .ok_or_else(|| {
                let known: Vec<_> = Platform::ALL.iter().map(|p| p.tuple()).collect();
                format!("unknown platform {tuple:?} (known: {})", known.join(", "))
            })
    }

    /// What a user reads in the FMU's documentation.
    pub fn description(self) -> &'static str {
        match self {
            Platform::X86_64Linux => "Linux x86-64 (glibc)",
            Platform::X86_64Windows => "Windows x64 (10 and later)",
            Platform::Aarch64Linux => "Linux on 64-bit ARM (glibc)",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directories_follow_each_version() {
        let dirs = |v| Platform::ALL.map(|p| p.dir(v));
        assert_eq!(
            dirs(FmiVersion::Fmi2),
            ["linux64", "win64", "aarch64-linux"]
        );
        assert_eq!(
            dirs(FmiVersion::Fmi3),
            ["x86_64-linux", "x86_64-windows", "aarch64-linux"]
        );
        assert_eq!(
            Platform::X86_64Windows.archive_path(FmiVersion::Fmi2, "M"),
            "binaries/win64/M.dll"
        );
        assert_eq!(
            Platform::Aarch64Linux.archive_path(FmiVersion::Fmi3, "M"),
            "binaries/aarch64-linux/M.so"
        );
    }

    #[test]
    fn tuples_round_trip_and_unknown_ones_are_named() {
        for p in Platform::ALL {
            assert_eq!(Platform::from_tuple(p.tuple()), Ok(p));
        }
        let e = Platform::from_tuple("aarch64-darwin").unwrap_err();
        assert!(
            e.contains("aarch64-darwin") && e.contains("x86_64-windows"),
            "{e}"
        );
    }
}
