//! Generates the raw PETSc bindings (`src/petsc/ffi.rs` includes them) against the system
//! PETSc found by pkg-config, and links it: Debian's 32-bit-index PETSc (`PETSc`), or with
//! the feature `petsc64` its 64-bit-index build (`PETSc64`, package libpetsc64-real-dev),
//! for problems past 2^31 nonzeros.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/petsc/wrapper.h");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    let (name, package) = if std::env::var_os("CARGO_FEATURE_PETSC64").is_some() {
        ("PETSc64", "libpetsc64-real-dev (run/setup --petsc64 does)")
    } else {
        ("PETSc", "libpetsc-real-dev (run/test does)")
    };
    let petsc = pkg_config::Config::new()
        .probe(name)
        .unwrap_or_else(|e| panic!("{name} not found by pkg-config ({e}): install {package}"));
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
        // The names PETSc's options parser takes for a viewer's format and file mode.
        .allowlist_var("Petsc(ViewerFormats|FileModes)")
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
