//! Loading a shared library and resolving its symbols on each platform an FMU ships for:
//! `dlopen`/`dlsym` on Linux (x86_64 and aarch64), `LoadLibraryW`/`GetProcAddress` on Windows
//! (the test binaries cross-built for `x86_64-pc-windows-gnu` run under Wine), and the file
//! name and folder of the libraries `scripts/build-fmus` builds.

use std::ffi::CString;
use std::os::raw::c_void;
use std::path::{Path, PathBuf};

/// An open shared library; closed on drop.
pub struct SharedLibrary {
    handle: *mut c_void,
    path: PathBuf,
}

// SAFETY: a module handle may be used and released from any thread (dlsym/dlclose and
// GetProcAddress/FreeLibrary are thread-safe); the FMUs keep no global state.
unsafe impl Send for SharedLibrary {}
// SAFETY: as above; resolving symbols does not mutate the handle.
unsafe impl Sync for SharedLibrary {}

impl SharedLibrary {
    /// Opens `path` (its symbols kept local to it on Linux, as FMU importers do).
    ///
    /// # Safety
    /// Loading a library runs its initializers.
    pub unsafe fn open(path: &Path) -> Result<SharedLibrary, String> {
        // SAFETY: forwarded from the caller.
        let handle = unsafe { os::open(path)? };
        Ok(SharedLibrary {
            handle,
            path: path.to_path_buf(),
        })
    }

    /// The address of the exported symbol `name`, or NULL.
    pub fn symbol(&self, name: &str) -> *mut c_void {
        let Ok(name) = CString::new(name) else {
            return std::ptr::null_mut();
        };
        // SAFETY: a live handle and a NUL-terminated name.
        unsafe { os::symbol(self.handle, &name) }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for SharedLibrary {
    fn drop(&mut self) {
        // SAFETY: the handle of `open`, closed once; whatever borrows the library (instances,
        // resolved functions in a struct that owns this) is gone by now.
        unsafe { os::close(self.handle) };
    }
}

/// The file name of a cdylib crate's library on the platform this importer is built for:
/// `lib<crate>.so` on Linux, `<crate>.dll` on Windows (as rustc names them).
pub fn library_file_name(crate_name: &str) -> String {
    use std::env::consts::{DLL_PREFIX, DLL_SUFFIX};
    format!("{DLL_PREFIX}{crate_name}{DLL_SUFFIX}")
}

/// The folder of the FMU libraries: `FMU_LIBRARY_DIR` when set (the cross-platform test runs
/// point it at `target/cross/<triple>/release`), otherwise the workspace's `target/release`.
pub fn library_dir() -> PathBuf {
    match std::env::var_os("FMU_LIBRARY_DIR") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("target")
            .join("release"),
    }
}

#[cfg(unix)]
mod os {
    use std::ffi::{CStr, CString};
    use std::os::raw::c_void;
    use std::path::Path;

    /// # Safety
    /// Runs the library's initializers.
    pub unsafe fn open(path: &Path) -> Result<*mut c_void, String> {
        let p = CString::new(path.to_string_lossy().as_bytes()).map_err(|e| e.to_string())?;
        // SAFETY: dlopen with a NUL-terminated path.
        let handle = unsafe { libc::dlopen(p.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if handle.is_null() {
            // SAFETY: dlerror returns a NUL-terminated message or NULL.
            let err = unsafe { libc::dlerror() };
            let msg = if err.is_null() {
                "unknown".into()
            } else {
                // SAFETY: non-NULL, NUL-terminated (above).
                unsafe { CStr::from_ptr(err) }
                    .to_string_lossy()
                    .into_owned()
            };
            return Err(format!("dlopen {}: {msg}", path.display()));
        }
        Ok(handle)
    }

    /// # Safety
    /// `handle` is live.
    pub unsafe fn symbol(handle: *mut c_void, name: &CStr) -> *mut c_void {
        // SAFETY: forwarded.
        unsafe { libc::dlsym(handle, name.as_ptr()) }
    }

    /// # Safety
    /// `handle` is live and closed once.
    pub unsafe fn close(handle: *mut c_void) {
        // SAFETY: forwarded.
        unsafe { libc::dlclose(handle) };
    }
}

#[cfg(windows)]
mod os {
    use std::ffi::CStr;
    use std::os::raw::{c_char, c_void};
    use std::os::windows::ffi::OsStrExt;
    use std::path::Path;

    #[link(name = "kernel32")]
    extern "system" {
        fn LoadLibraryW(name: *const u16) -> *mut c_void;
        fn GetProcAddress(module: *mut c_void, name: *const c_char) -> *mut c_void;
        fn FreeLibrary(module: *mut c_void) -> i32;
        fn GetLastError() -> u32;
    }

    /// # Safety
    /// Runs the library's initializers (DllMain).
    pub unsafe fn open(path: &Path) -> Result<*mut c_void, String> {
        // A Unix-style absolute path ("/work/…") is relative to the current drive, which is
        // where Wine maps the Unix root: it resolves as given. Backslashes for LoadLibraryW,
        // which does not search the DLL's folder for its dependencies otherwise.
        let wide: Vec<u16> = path
            .as_os_str()
            .encode_wide()
            .map(|c| {
                if c == u16::from(b'/') {
                    u16::from(b'\\')
                } else {
                    c
                }
            })
            .chain(std::iter::once(0))
            .collect();
        // SAFETY: a NUL-terminated UTF-16 path.
        let handle = unsafe { LoadLibraryW(wide.as_ptr()) };
        if handle.is_null() {
            // SAFETY: no other call since LoadLibraryW on this thread.
            let code = unsafe { GetLastError() };
            return Err(format!(
                "LoadLibraryW {}: error {code} (126: the DLL or a DLL it imports not found)",
                path.display()
            ));
        }
        Ok(handle)
    }

    /// # Safety
    /// `handle` is live.
    pub unsafe fn symbol(handle: *mut c_void, name: &CStr) -> *mut c_void {
        // SAFETY: forwarded.
        unsafe { GetProcAddress(handle, name.as_ptr()) }
    }

    /// # Safety
    /// `handle` is live and released once.
    pub unsafe fn close(handle: *mut c_void) {
        // SAFETY: forwarded.
        unsafe { FreeLibrary(handle) };
    }
}
