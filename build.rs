//! Generates the raw PETSc bindings (`src/petsc/ffi.rs` includes them) against the system
//! PETSc found by pkg-config, and links it.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/petsc/wrapper.h");
    let petsc = pkg_config::Config::new()
        .probe("PETSc")
        .expect("PETSc not found by pkg-config: install libpetsc-real-dev (run/test does)");
    let mpi = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("mpi-c")
        .expect("mpi-c not found by pkg-config: install libopenmpi-dev (run/test does)");

    let mut builder = bindgen::Builder::default()
        .header("src/petsc/wrapper.h")
        .allowlist_function("(Petsc|Mat|Vec|KSP|PC|IS|MatNullSpace).*")
        .allowlist_type("(Petsc|Mat|Vec|KSP|PC|IS|MatNullSpace|InsertMode|NormType|ScatterMode).*")
        .allowlist_var("(PETSC|MAT|KSP|PC|VEC|petsc).*")
        .allowlist_var("PETSC_COMM_WORLD")
        // MPI's handle types come from rsmpi (`mpi::ffi`), so a communicator passes to
        // PETSc as it is, without a cast.
        .blocklist_type("MPI_(Comm|Datatype|Request|File|Offset)|ompi_.*")
        .raw_line("pub use mpi::ffi::{MPI_Comm, MPI_Datatype, MPI_File, MPI_Offset, MPI_Request};")
        .default_enum_style(bindgen::EnumVariation::Consts)
        .layout_tests(false)
        .generate_comments(false);
    for p in petsc.include_paths.iter().chain(mpi.include_paths.iter()) {
        builder = builder.clang_arg(format!("-I{}", p.display()));
    }
    let bindings = builder.generate().expect("bindgen failed on petsc.h");
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
    bindings
        .write_to_file(out.join("petsc_bindings.rs"))
        .expect("cannot write PETSc bindings");
}
