//! The C interface of libliggghts.so.3 (library.h), loaded at run time with libloading
//! (one load per process, never unloaded), and the libc calls the in-process side needs
//! around it (an exit hook, redirecting the standard output LIGGGHTS prints to directly).

use std::ffi::{c_char, c_int, c_void};
use std::path::Path;
use std::sync::OnceLock;

/// Function pointers of the C library interface (library.h).
pub(super) struct Api {
    pub(super) open_no_mpi: unsafe extern "C" fn(c_int, *mut *mut c_char, *mut *mut c_void),
    pub(super) close: unsafe extern "C" fn(*mut c_void),
    pub(super) command: unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_char,
    pub(super) extract_global: unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_void,
    pub(super) extract_atom: unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_void,
    pub(super) extract_fix:
        unsafe extern "C" fn(*mut c_void, *const c_char, c_int, c_int, c_int, c_int) -> *mut c_void,
    pub(super) get_natoms: unsafe extern "C" fn(*mut c_void) -> c_int,
}

/// The shared library the backend loads.
pub const LIBRARY: &str = "libliggghts.so.3";

/// The library, loaded once per process and never unloaded (MPI and LIGGGHTS keep global
/// state that does not survive an unload); why it cannot be loaded.
pub(super) fn api() -> Result<&'static Api, String> {
    static API: OnceLock<Result<Api, String>> = OnceLock::new();
    API.get_or_init(load)
        .as_ref()
        .map_err(|reason| reason.clone())
}

fn load() -> Result<Api, String> {
    // RTLD_GLOBAL: Open MPI's plugins, loaded by MPI_Init, resolve libmpi's symbols globally.
    let lib = unsafe {
        libloading::os::unix::Library::open(
            Some(LIBRARY),
            libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
        )
    }
    .map_err(|e| e.to_string())?;
    let lib: &'static libloading::os::unix::Library = Box::leak(Box::new(lib));
    macro_rules! sym {
        ($name:literal) => {
            *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                .map_err(|e| format!("symbol {}: {e}", $name))?
        };
    }
    Ok(Api {
        open_no_mpi: sym!("lammps_open_no_mpi"),
        close: sym!("lammps_close"),
        command: sym!("lammps_command"),
        extract_global: sym!("lammps_extract_global"),
        extract_atom: sym!("lammps_extract_atom"),
        extract_fix: sym!("lammps_extract_fix"),
        get_natoms: sym!("lammps_get_natoms"),
    })
}

extern "C" {
    pub(super) fn atexit(callback: extern "C" fn()) -> c_int;
    fn dup(fd: c_int) -> c_int;
    fn dup2(from: c_int, to: c_int) -> c_int;
    fn close(fd: c_int) -> c_int;
    fn fflush(stream: *mut c_void) -> c_int;
}

/// Runs `f` with the process's standard output appended to `file`: LIGGGHTS's
/// `read_restart` prints its version with `printf`, past its `-screen` file.
pub(super) fn stdout_to<T>(file: &Path, f: impl FnOnce() -> T) -> T {
    use std::io::Write;
    use std::os::fd::AsRawFd;
    let Ok(target) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(file)
    else {
        return f();
    };
    let _ = std::io::stdout().flush();
    let saved = unsafe {
        fflush(std::ptr::null_mut());
        dup(1)
    };
    if saved < 0 {
        return f();
    }
    unsafe { dup2(target.as_raw_fd(), 1) };
    let out = f();
    unsafe {
        fflush(std::ptr::null_mut());
        dup2(saved, 1);
        close(saved);
    }
    out
}
