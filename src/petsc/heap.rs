//! The C allocator that Rust and PETSc share (glibc's `malloc`).

#[cfg(target_env = "gnu")]
extern "C" {
    fn malloc_trim(pad: usize) -> std::ffi::c_int;
}

/// Hands the allocator's free memory back to the operating system (glibc's
/// `malloc_trim(0)`; elsewhere nothing). glibc keeps the pages of freed small and
/// mid-sized blocks for reuse, while large blocks (PETSc's matrix and multigrid arrays)
/// are mapped afresh: the memory of a freed structure made of many blocks (the whole
/// lattice) would otherwise stay resident beside them.
pub fn return_free_heap() {
    // SAFETY: malloc_trim only releases memory that no allocation holds.
    #[cfg(target_env = "gnu")]
    unsafe {
        malloc_trim(0);
    }
}
