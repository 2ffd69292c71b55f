//! The file system through the C library: free disk space (`statvfs`), named pipes
//! (`mkfifo`).

use std::ffi::CString;
use std::os::unix::ffi::OsStrExt;
use std::path::Path;

/// Bytes that this process may still write on the file system holding `path`.
pub fn free_disk_bytes(path: &Path) -> std::io::Result<u64> {
    let name = CString::new(path.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::other("a NUL byte in the path"))?;
    // SAFETY: statvfs is plain data; the C library fills it on success.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a NUL-terminated path and a valid out-pointer.
    if unsafe { libc::statvfs(name.as_ptr(), &mut st) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // Both are u64 on Linux (fsblkcnt_t, unsigned long).
    Ok(st.f_bavail.saturating_mul(st.f_frsize))
}

/// Makes a named pipe (FIFO) at `path`, as `mkfifo(1)` does. The tests put one where a
/// file should be; made here rather than by spawning `mkfifo`, since a child spawned while
/// another test thread holds a checkpoint folder's lock shares that lock until it execs.
pub fn make_fifo(path: &Path) -> std::io::Result<()> {
    let name = CString::new(path.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::other("a NUL byte in the path"))?;
    // SAFETY: a NUL-terminated path.
    if unsafe { libc::mkfifo(name.as_ptr(), 0o600) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}
