//! One linear elastic solve of a scene with one method on all MPI ranks.

pub mod assembly;
pub mod constraints;
pub mod dense;
pub mod exchange;
pub mod guards;
pub mod loads;
pub mod nearnull;
pub mod resolve;
pub mod scaling;
pub mod startup;
pub mod timer;

use crate::error::Error;
use crate::lattice::Figures;
use crate::methods::{Method, Model};
use crate::partition::local::LocalLattice;
use crate::petsc::{
    BlockOperator, IndexSet, Int, Ksp, KspSettings, Matrix, Petsc, SolveOutcome, Vector,
};
use crate::pow2;
use crate::scenes::Scene;
use mpi::traits::*;
use std::path::Path;
use timer::{Phase, Timer};

/// The default solver: conjugate gradients with algebraic multigrid.
pub const DEFAULT_KSP: &str = "cg";
/// The default preconditioner.
pub const DEFAULT_PC: &str = "gamg";
/// The default relative residual tolerance.
pub const DEFAULT_RTOL: f64 = 1e-10;
/// The default GAMG strength threshold (PETSc's is 0): with hlsm's DOFs scaled, 0 is
/// within 15 % of it in time on the four scenes of `study solvers`, 0.05 within 6 % but
/// for the cantilever (1.7x) (README, Performance; `-pc_gamg_threshold` overrides it).
pub const DEFAULT_GAMG_THRESHOLD: f64 = 0.01;

/// The default solver, which PETSc options override.
pub const DEFAULT_SOLVER: KspSettings<'static> = KspSettings {
    ksp_type: DEFAULT_KSP,
    pc_type: DEFAULT_PC,
    rtol: DEFAULT_RTOL,
    gamg_threshold: DEFAULT_GAMG_THRESHOLD,
};

/// Everything a solve shares between methods: the scene and this rank's part of it.
pub struct Problem<'a, C: Communicator> {
    /// The scene: material, supports, loads (its lattice may have been freed).
    pub scene: &'a Scene,
    /// The whole lattice's figures.
    pub figures: &'a Figures,
    /// This rank's part of the lattice.
    pub local: &'a LocalLattice,
    /// Its ghost exchange.
    pub halo: &'a exchange::Halo,
    /// The first particle of each body (hlsm's strain pins).
    pub firsts: &'a [usize],
    /// The communicator PETSc runs on.
    pub world: &'a C,
    /// Assemble a second time into the same pattern and time it (the fracture path).
    pub reassemble: bool,
    /// Run hlsm layouts with spurious zero-energy modes anyway.
    pub allow_spurious_modes: bool,
    /// Apply the solver guards (redirect CG on indefinite matrices).
    pub solver_guard: bool,
}

impl<C: Communicator> Problem<'_, C> {
    /// The model of `method` on this problem's lattice.
    pub fn model(&self, method: Method) -> Model {
        self.scene.model_with(method, self.figures.alpha2d)
    }
}

/// The result of one solve on one rank.
pub struct Solution {
    /// Method and material data.
    pub model: Model,
    /// Solution per local particle block (owned, then ghosts), physical units.
    pub dofs: Vec<f64>,
    /// How the Krylov solve ended.
    pub outcome: SolveOutcome,
    /// Mallocs during assembly (must be 0).
    pub assembly_mallocs: u64,
    /// Stored nonzeros.
    pub nnz: u64,
    /// Global number of unknowns.
    pub dof_count: usize,
    /// Wall time of assembly (s, this rank).
    pub assemble_s: f64,
    /// Wall time of a second assembly into the same pattern, if asked for (s, this rank).
    pub reassemble_s: Option<f64>,
    /// Wall time of constraints, preconditioner set-up and solve (s, this rank).
    pub solve_s: f64,
    /// The part of `solve_s` before the Krylov iterations: constraints and
    /// preconditioner set-up (s, this rank).
    pub setup_s: f64,
    /// This rank's peak memory at the end of assembly and of the solve (MiB).
    pub memory_mib: [f64; 2],
    /// What the guards decided (a redirected solver, a layout run anyway).
    pub notes: Vec<String>,
    /// What the Krylov method multiplied with (`aij` or `block`).
    pub operator: &'static str,
}

/// Assembles and solves `problem` with `method`: assemble (and time a reassembly if
/// asked), then constrain, set up and solve.
pub fn solve<C: Communicator>(
    petsc: &Petsc,
    timer: &Timer<'_>,
    problem: &Problem<'_, C>,
    method: Method,
) -> Result<Solution, Error> {
    let model = problem.model(method);
    let matmult = matmult_count(petsc)?;
    // Every rank runs the guard; one verdict, printed once.
    let guard = guards::spurious_modes(&model, problem.allow_spurious_modes);
    let mut notes: Vec<String> = crate::error::agree(problem.world, guard)?
        .into_iter()
        .collect();
    let (mut a, asm) = {
        let _t = timer.scope(Phase::Assemble)?;
        assemble(petsc, problem, &model)?
    };
    if problem.reassemble {
        let _t = timer.scope(Phase::Reassemble)?;
        a.zero_entries()?;
        asm.add_to(&mut a, &model, problem.local)?;
        a.assemble()?;
    }
    let (mallocs, nnz) = a.info()?;
    let (x, op, outcome) = {
        let _t = timer.scope(Phase::Solve)?;
        let (mut x, mut b, op, mut ksp, exponent) = {
            let _s = timer.scope(Phase::Setup)?;
            let _clear = clear_products(petsc)?;
            let (x, b, exponent) = constrain(petsc, problem, method, &asm.scale, &mut a)?;
            let mut ksp = solver(petsc, problem, &model, &a, &mut notes)?;
            let op = block_operator(petsc, &mut ksp, &a, false, &mut notes)?;
            ksp.set_up()
                .map_err(|e| solver_error(petsc, e, op.is_none()))?;
            (x, b, op, ksp, exponent)
        };
        let outcome = ksp
            .solve(&mut b, &mut x, exponent)
            .map_err(|e| solver_error(petsc, e, op.is_none()))?;
        (x, op, converged(&model, outcome)?)
    };
    if let Some(count) = matmult {
        let (mut y, _) = Vector::pair_for(&a)?;
        let _t = timer.scope(Phase::MatMult)?;
        for _ in 0..count {
            match &op {
                Some(op) => op.mult(&x, &mut y)?,
                None => a.mult(&x, &mut y)?,
            }
        }
    }
    let dofs = local_solution(problem, &x, &asm.scale)?;
    Ok(Solution {
        model,
        dofs,
        outcome,
        assembly_mallocs: mallocs,
        nnz,
        dof_count: problem.figures.particles * method.dofs_per_particle(),
        assemble_s: timer.take(Phase::Assemble),
        reassemble_s: problem.reassemble.then(|| timer.take(Phase::Reassemble)),
        solve_s: timer.take(Phase::Solve),
        setup_s: timer.take(Phase::Setup),
        memory_mib: [
            timer.peak_mib(Phase::Assemble),
            timer.peak_mib(Phase::Solve),
        ],
        notes,
        operator: operator_name(op.is_some()),
    })
}

/// PETSc's option to free a matrix product's intermediate data once it is computed:
/// GAMG's triple products kept on more than one rank as much memory per rank as the
/// whole hierarchy of one rank (README, Scaling). A single solve never reuses them; a
/// fracture run's rare preconditioner rebuilds form them again.
const PRODUCT_CLEAR: &str = "-mat_product_clear";

/// Sets `PRODUCT_CLEAR` until the scope drops, unless the options give it.
pub fn clear_products(petsc: &Petsc) -> Result<Option<crate::petsc::OptionsScope<'_>>, Error> {
    if petsc.has_option(PRODUCT_CLEAR)? {
        return Ok(None);
    }
    Ok(Some(petsc.scoped_options(&[(PRODUCT_CLEAR, None)])?))
}

/// The PETSc option `-hlsm_matmult_bench N`: N products with the assembled matrix after
/// the solve, in their own log stage (`matmult`), which `run/bench` reads from
/// `-log_view` as the fine-level `MatMult` alone.
pub const MATMULT_BENCH: &str = "-hlsm_matmult_bench";

/// The largest count [`MATMULT_BENCH`] takes.
const MATMULT_BENCH_MAX: usize = 100_000;

/// The count [`MATMULT_BENCH`] asks for, if it is given; bad input if it is not a count.
fn matmult_count(petsc: &Petsc) -> Result<Option<usize>, Error> {
    if !petsc.has_option(MATMULT_BENCH)? {
        return Ok(None);
    }
    let value = petsc.option(MATMULT_BENCH)?.unwrap_or_default();
    value
        .parse::<usize>()
        .ok()
        .filter(|&n| n <= MATMULT_BENCH_MAX)
        .map(Some)
        .ok_or_else(|| {
            Error::Input(format!(
                "PETSc option {MATMULT_BENCH}: '{value}' is not a count of at most {MATMULT_BENCH_MAX}"
            ))
        })
}

/// The PETSc option `-hlsm_block_operator [true|false]`: CG and the finest multigrid
/// level multiply with a block copy of the assembled matrix ([`BlockOperator`]) instead
/// of PETSc's AIJ product (more memory, faster products; README, Performance). On by
/// default in fracture runs, whose re-solves multiply with one matrix many times; off
/// for a single solve.
pub const BLOCK_OPERATOR: &str = "-hlsm_block_operator";

/// PETSc's words for a boolean option's value, as `PetscOptionsGetBool` reads them (no
/// value: true).
const PETSC_BOOLS: &[(&str, bool)] = &[
    ("", true),
    ("1", true),
    ("true", true),
    ("yes", true),
    ("on", true),
    ("0", false),
    ("false", false),
    ("no", false),
    ("off", false),
];

/// What the command line says of [`BLOCK_OPERATOR`]: `None` if it is not given; bad
/// input if its value is not one of PETSc's boolean words.
pub fn block_operator_setting(petsc: &Petsc) -> Result<Option<bool>, Error> {
    let Some(value) = petsc.option(BLOCK_OPERATOR)? else {
        return Ok(None);
    };
    PETSC_BOOLS
        .iter()
        .find(|(word, _)| word.eq_ignore_ascii_case(&value))
        .map(|&(_, on)| Some(on))
        .ok_or_else(|| {
            Error::Input(format!(
                "PETSc option {BLOCK_OPERATOR} '{value}': expected true or false (or no value)"
            ))
        })
}

/// hlsm-par's own PETSc options; any other `-hlsm_` option is bad input (a misspelling,
/// or `-hlsm_block_operator=false`, which PETSc reads as one name).
pub const OWN_OPTIONS: &[&str] = &[
    BLOCK_OPERATOR,
    MATMULT_BENCH,
    scaling::NO_DOF_SCALING,
    nearnull::RIGID_ONLY,
];

/// The deepest multigrid level whose options [`level_options`] names.
const LEVELS: usize = 30;

/// The names of the multigrid smoothers' option `-ksp_{suffix}`: for every level
/// (`-mg_levels_ksp_...`) and for each (`-mg_levels_N_ksp_...`, N up to `LEVELS`).
pub fn level_options(suffix: &str) -> impl Iterator<Item = String> + '_ {
    std::iter::once(format!("-mg_levels_ksp_{suffix}"))
        .chain((0..LEVELS).map(move |k| format!("-mg_levels_{k}_ksp_{suffix}")))
}

/// The first option given that views the Krylov operator or the finest multigrid
/// level's (`-ksp_view_mat`, `-mg_levels_ksp_view_mat`, `-mg_levels_N_ksp_view_mat`),
/// which PETSc can neither show nor write when it is the block copy.
pub fn operator_viewer(petsc: &Petsc) -> Result<Option<String>, Error> {
    for name in operator_viewer_options() {
        if petsc.option(&name)?.is_some() {
            return Ok(Some(name));
        }
    }
    Ok(None)
}

/// The options that view the operator: `-ksp_view_mat` and the multigrid levels'.
fn operator_viewer_options() -> impl Iterator<Item = String> {
    std::iter::once("-ksp_view_mat".to_string()).chain(level_options("view_mat"))
}

/// The summary's name of the operator: `block` for the copy, else `aij`.
pub fn operator_name(block: bool) -> &'static str {
    if block {
        "block"
    } else {
        "aij"
    }
}

/// The preconditioners the block operator serves: built from the preconditioning
/// matrix alone, or multiplying with the operator only (`bjacobi` on more than one rank
/// and `eisenstat` need the operator to be the assembled matrix).
pub const BLOCK_OPERATOR_PCS: &[&str] = &[
    "gamg", "mg", "ml", "hypre", "jacobi", "pbjacobi", "sor", "none",
];

/// The block copy of `a` if [`BLOCK_OPERATOR`] asks for it (or, not given, if
/// `by_default`) and `ksp` can use it (a Krylov method, one of [`BLOCK_OPERATOR_PCS`]),
/// set as `ksp`'s operator; otherwise a note says why it is not used. By default it
/// also gives way to an [`operator_viewer`], which PETSc cannot do with a shell (given,
/// the two together are bad input, checked at start-up).
fn block_operator<'p>(
    petsc: &'p Petsc,
    ksp: &mut Ksp<'p>,
    a: &Matrix<'p>,
    by_default: bool,
    notes: &mut Vec<String>,
) -> Result<Option<BlockOperator<'p>>, Error> {
    let given = block_operator_setting(petsc)?;
    if !given.unwrap_or(by_default) {
        return Ok(None);
    }
    let (kt, pt) = (ksp.type_name()?, ksp.pc_type()?);
    let viewed = given.is_none() && operator_viewer(petsc)?.is_some();
    if kt == "preonly" || !BLOCK_OPERATOR_PCS.contains(&pt.as_str()) || viewed {
        // Only a choice the user made needs a word.
        if given.is_some() {
            notes.push(format!(
                "{BLOCK_OPERATOR} not used with KSP {kt} and PC {pt} (only with a Krylov method and PC {}): the assembled matrix is the operator",
                BLOCK_OPERATOR_PCS.join(", ")
            ));
        }
        return Ok(None);
    }
    let op = BlockOperator::copy_of(petsc, a)?;
    ksp.use_operator(&op, a, !petsc.has_option("-pc_use_amat")?)?;
    Ok(Some(op))
}

/// The matrix of this rank's triangles, exactly preallocated, assembled.
fn assemble<'p, C: Communicator>(
    petsc: &'p Petsc,
    problem: &Problem<'_, C>,
    model: &Model,
) -> Result<(Matrix<'p>, assembly::Assembly), Error> {
    let scale = scaling::DofScale::for_run(petsc, model.method, problem.figures)?;
    let asm = assembly::Assembly::new(problem.local, scale);
    let bs = model.method.dofs_per_particle();
    let entries: usize = asm
        .diag
        .iter()
        .chain(&asm.offdiag)
        .map(|&b| b as usize)
        .sum::<usize>()
        * bs
        * bs;
    crate::error::agree(
        problem.world,
        index_limits(problem.figures.particles * bs, entries).map_err(Error::Input),
    )?;
    let owned = problem.local.owned;
    let mut a = Matrix::preallocated(petsc, owned, bs, &asm.diag, &asm.offdiag)?;
    a.own_rows_only()?;
    asm.add_to(&mut a, model, problem.local)?;
    a.assemble()?;
    Ok((a, asm))
}

/// Bad input if PETSc's index type cannot number the `global_dofs` unknowns or this
/// rank's `local_entries` stored matrix entries (the row pointers of its rows).
pub fn index_limits(global_dofs: usize, local_entries: usize) -> Result<(), String> {
    let limit = |what: &str, n: usize| {
        if crate::petsc::fits_index(n) {
            Ok(())
        } else {
            Err(format!(
                "{n} {what} exceed PETSc's {}-bit indices: build with --features petsc64 (run/setup --petsc64 installs libpetsc64-real-dev), or use more ranks",
                crate::petsc::INDEX_BITS
            ))
        }
    };
    limit("unknowns", global_dofs)?;
    limit("matrix entries on one rank", local_entries)
}

/// The loads as the right-hand side and the prescribed DOFs eliminated symmetrically
/// (their values in `x`); the near-null space set for GAMG; the power of two the system
/// is scaled by ([`constrain_into`]).
fn constrain<'p, C: Communicator>(
    petsc: &'p Petsc,
    problem: &Problem<'_, C>,
    method: Method,
    scale: &scaling::DofScale,
    a: &mut Matrix<'p>,
) -> Result<(Vector<'p>, Vector<'p>, i32), Error> {
    let (mut x, _) = Vector::pair_for(a)?;
    let forces = loads::owned_forces(problem.scene, problem.local, method);
    let prescribed = constraints::prescribed(problem.scene, method, problem.firsts);
    let mut exponent = None;
    let b = constrain_into(
        petsc,
        problem,
        scale,
        a,
        &mut x,
        &forces,
        &prescribed,
        None,
        &mut exponent,
    )?;
    Ok((x, b, exponent.unwrap_or(0)))
}

/// How far (a power of two) the constrained stiffness's largest diagonal entry may lie
/// from 1 before [`constrain_into`] scales the system: `2^64` is about 1.8e19.
const MATRIX_RANGE: i32 = 64;

/// The right-hand side `forces` (per owned local particle block) with the
/// `prescribed` DOFs eliminated symmetrically from `a`: their values go into `x`, the
/// other entries of `x` stay (an initial guess). Both enter in the variables of `scale`.
/// The system is then scaled by `2^exponent` on both sides, the exponent found here if
/// it is `None` (a resolver keeps the first for the preconditioner it reuses).
/// Sets the near-null space (without the particles `loose` says, per owned particle, if given).
#[allow(clippy::too_many_arguments)]
fn constrain_into<'p, C: Communicator>(
    petsc: &'p Petsc,
    problem: &Problem<'_, C>,
    scale: &scaling::DofScale,
    a: &mut Matrix<'p>,
    x: &mut Vector<'p>,
    forces: &[f64],
    prescribed: &[constraints::Prescribed],
    loose: Option<&[bool]>,
    exponent: &mut Option<i32>,
) -> Result<Vector<'p>, Error> {
    let local = problem.local;
    let bs = scale.block_size();
    let (_, mut b) = Vector::pair_for(a)?;
    b.write(|v| {
        v.copy_from_slice(forces);
        scale.loads_to_system(v);
    })?;
    let (mut rows, mut values): (Vec<Int>, Vec<f64>) = (Vec::new(), Vec::new());
    for p in prescribed {
        if let Some(k) = local.owned_of(p.particle) {
            let c = p.component.index();
            rows.push((local.new[k] * bs + c) as Int);
            values.push(scale.unknown_to_system(c, p.value));
        }
    }
    let first_row = local.first_new() * bs;
    x.write(|v| {
        for (&r, &val) in rows.iter().zip(&values) {
            v[r as usize - first_row] = val;
        }
    })?;
    let diag = a.diagonal_mean()?;
    a.zero_rows_columns(&IndexSet::general(petsc, &rows)?, diag, x, &mut b)?;
    // A stiffness far from 1 (E = 1e35) overflowed GAMG's graph on one rank. Both sides
    // times a power of two: exact, and the same solution. From the largest diagonal
    // entry, a maximum, the same on every rank for every rank count.
    let k = match exponent {
        Some(k) => *k,
        None => *exponent.insert(pow2::exponent_to_unit(a.diagonal_max_abs()?, MATRIX_RANGE)),
    };
    a.scale_by_power_of_two(k)?;
    b.scale_by_power_of_two(k)?;
    let near_null = nearnull::rigid_body_modes(petsc, local, bs, loose)?;
    a.set_near_null_space(&near_null)?;
    Ok(b)
}

/// Whether option `name` (with or without its dash) makes a PETSc object print or write:
/// a monitor, a viewer, the converged reason.
fn views(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    ["monitor", "view", "converged_reason"]
        .iter()
        .any(|w| n.contains(w))
        && !startup::takes_no_viewer(&n)
}

/// Whether option `name` (without its dash) is hidden from the probe as a viewer: all
/// but `-log_view` and its kin, which report the run. The probe is not the user's
/// system, and what a viewer names is checked by [`viewer_values`].
fn prints(name: &str) -> bool {
    views(name) && !name.to_ascii_lowercase().starts_with("log_")
}

/// The viewer types PETSc's options parser takes (a type ends with one of them).
const VIEWER_TYPES: [&str; 10] = [
    "ascii", "binary", "draw", "socket", "matlab", "saws", "vtk", "hdf5", "glvis", "exodusii",
];

/// Bad input if a viewer or monitor option's value `type:file:format:mode` has a type,
/// format or file mode PETSc does not know, or names a file in a folder that does not
/// exist (`-ksp_monitor ascii:/no/such/x.txt`). PETSc found these only when the run's
/// solver read the option, after the lattice was built; and it opens a file on rank 0
/// alone, where its error left the other ranks waiting in a collective for ever. Run on
/// rank 0, the rank that opens the files; the caller shares the verdict.
fn viewer_values(petsc: &Petsc, out: Option<&Path>) -> Result<(), Error> {
    let mut named: Vec<(String, String)> = petsc
        .unused_options()?
        .into_iter()
        .filter_map(|(name, value)| value.map(|v| (format!("-{name}"), v)))
        .collect();
    // `-log_view`, which PETSc reads at start-up, was checked before it started
    // (`startup`).
    for name in operator_viewer_options() {
        if let Some(v) = petsc.option(&name)? {
            named.push((name, v));
        }
    }
    // PETSc printed an error on every rank for a draw viewer with no X display, and went on.
    let mut x_display = std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty());
    for o in ["-nox", "-x_virtual", "-draw_type", "-display"] {
        x_display |= petsc.has_option(o)?;
    }
    for (name, value) in named
        .into_iter()
        .filter(|(name, value)| views(name) && !sets_viewers(name) && !plain_value(name, value))
    {
        let what = viewer_defect(&name, &value, out).or_else(|| {
            (draws_on_x(&value) && !x_display).then(|| {
                "a draw viewer opens an X window, and DISPLAY is not set (PETSc printed an error on every rank and went on)".to_string()
            })
        });
        if let Some(what) = what {
            return Err(Error::Input(format!("PETSc option {name} {value}: {what}")));
        }
    }
    Ok(())
}

/// Whether the viewer `type:drawing type:file` draws in an X window: a draw viewer with
/// no drawing type or `x`.
fn draws_on_x(value: &str) -> bool {
    let fields: Vec<&str> = value.split(':').collect();
    let drawing = fields.get(1).copied().unwrap_or("");
    fields[0].ends_with("draw") && (drawing.is_empty() || drawing.eq_ignore_ascii_case("x"))
}

/// What PETSc would refuse in viewer option `name`'s value `type:file:format:mode`, if
/// anything: a type, format or file mode it does not know, a format a text monitor
/// crashed on, a file it cannot write ([`crate::files::unwritable`]: PETSc's error
/// opening `/proc/x` hung the job at its end, or stopped it with the ranks out of step).
pub fn viewer_defect(name: &str, value: &str, out: Option<&Path>) -> Option<String> {
    let fields: Vec<&str> = value.split(':').collect();
    // PETSc matches the type by its end, case and all; none is ascii.
    let kind = if fields[0].is_empty() {
        "ascii"
    } else {
        fields[0]
    };
    if !VIEWER_TYPES.iter().any(|t| kind.ends_with(t)) {
        return Some(format!(
            "unknown viewer type {kind} (one of {})",
            VIEWER_TYPES.join(", ")
        ));
    }
    // A draw viewer reads its second field as a drawing type, and its third as a file
    // for the drawing types that write one (tikz, image), else as a format.
    let draw = kind.ends_with("draw");
    let draws_file = fields
        .get(1)
        .is_some_and(|t| t.eq_ignore_ascii_case("tikz") || t.eq_ignore_ascii_case("image"));
    let file = match (draw, draws_file) {
        (false, _) => fields.get(1),
        (true, true) => fields.get(2),
        (true, false) => None,
    }
    .filter(|f| !f.is_empty());
    let known = |names: Vec<String>, x: &str| names.iter().any(|n| n.eq_ignore_ascii_case(x));
    if !draw {
        if let Some(f) = fields.get(2).filter(|f| !f.is_empty()) {
            if !known(crate::petsc::viewer_formats(), f) {
                return Some(format!(
                    "unknown viewer format {f} (PETSc's formats: ascii_info, ascii_info_detail, ascii_matlab, ...)"
                ));
            }
            let monitor = name.to_ascii_lowercase().contains("monitor");
            if monitor && kind.ends_with("ascii") && !f.eq_ignore_ascii_case("default") {
                return Some(format!(
                    "PETSc 3.18's text monitors take no format ({f} crashed the run); leave it out"
                ));
            }
        }
        if let Some(m) = fields.get(3).filter(|m| !m.is_empty()) {
            if !known(crate::petsc::file_modes(), m) {
                return Some(format!(
                    "unknown file mode {m} (read, write, append, update, append_update)"
                ));
            }
        }
    }
    file.and_then(|f| crate::files::unwritable(f, out))
}

/// Whether `value` of option `name` (named like a viewer, [`views`]) is a logical value
/// or a number under a name longer than a viewer's own (`-pc_gasm_view_subdomains true`,
/// `-mat_partitioning_view_imbalance 1`): such options are switches, and PETSc judges
/// them. A viewer's own name (`-ksp_view`, `-ksp_monitor`, `-ksp_converged_reason`) is
/// still checked: PETSc 3.18 refuses `-ksp_view true` ("Unsupported viewer true").
fn plain_value(name: &str, value: &str) -> bool {
    let n = name.to_ascii_lowercase();
    let own = ["view", "monitor", "converged_reason"]
        .iter()
        .any(|w| n.ends_with(&format!("_{w}")));
    !own && (startup::is_logical(value) || value.parse::<f64>().is_ok())
}

/// Whether option `name` (with or without its dash) sets viewers or monitors up without
/// naming one (`-viewer_binary_skip_info`, `-ksp_monitor_cancel`,
/// `-ksp_monitor_pause_final`): its value is no viewer.
fn sets_viewers(name: &str) -> bool {
    let n = name.trim_start_matches('-').to_ascii_lowercase();
    n.starts_with("viewer_") || n.ends_with("_cancel") || n.ends_with("_pause_final")
}

/// Whether option `name` (without its dash) asks for a number of blocks
/// (`-pc_bjacobi_blocks`, `-pc_asm_blocks`, ...), which the probe's few rows may not
/// have: each rank's part is checked against them (`Session::check`).
pub fn counts_blocks(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with("_blocks")
}

/// Bad input unless PETSc takes the solver and matrix types the options name
/// (`-ksp_type`, `-pc_type`, `-mat_type`) and the values of the options they read: a
/// probe solver on a one-row-per-rank identity reads them and sets itself up as a solve
/// would, before anything is built or written. It does not solve: what a solve does with
/// the options may depend on the system's size (`-pc_bjacobi_blocks 3` on its 2 rows
/// hung, PC eisenstat crashed on it). Hidden from it: the options that print (viewers,
/// monitors), as it is not the user's system, and block counts, which its rows may not
/// reach.
pub fn check_solver_options<C: Communicator>(
    petsc: &Petsc,
    world: &C,
    out: Option<&Path>,
) -> Result<(), Error> {
    // Before the probe, which every rank must enter.
    let viewers = if world.rank() == 0 {
        viewer_values(petsc, out)
    } else {
        Ok(())
    };
    let viewers = crate::error::agree(world, viewers);
    if viewers.is_err() {
        // The log goes nowhere when the run stops here (and PETSc would open the file
        // refused, on rank 0 alone, at its end).
        petsc.clear_option("-log_view")?;
    }
    viewers?;
    let mut hidden: Vec<String> = petsc
        .unused_options()?
        .into_iter()
        .filter(|(name, _)| prints(name) || counts_blocks(name))
        .map(|(name, _)| format!("-{name}"))
        .collect();
    // Fieldsplit takes its fields from the matrix's block size (2 or 4 here), which the
    // probe's one row does not have ("must have at least two fields"): it meets the
    // real matrix only.
    if petsc
        .option("-pc_type")?
        .is_some_and(|p| p.eq_ignore_ascii_case("fieldsplit"))
    {
        hidden.push("-pc_type".into());
    }
    let _hidden = petsc.hidden_options(&hidden)?;
    let probe = || -> Result<(), crate::petsc::Error> {
        let mut a = Matrix::preallocated(petsc, 1, 1, &[1], &[0])?;
        let row = [world.rank() as Int];
        a.add_blocked(&row, &row, &[1.0])?;
        a.assemble()?;
        // As every solve has one (ML asks for it).
        let mut constant = Vector::new(petsc, 1, 1)?;
        constant.set_all(1.0)?;
        a.set_near_null_space(&crate::petsc::NullSpace::from_vectors(
            petsc,
            vec![constant],
        )?)?;
        Ksp::new(petsc, &a, &DEFAULT_SOLVER)?.set_up()
    };
    probe().map_err(|e| {
        Error::Input(format!(
            "PETSc options: {} (the options PETSc read: {})",
            e.message,
            options_read(petsc)
        ))
    })
}

/// The options PETSc has read, for a message on a value it refused (its own message does
/// not name the option), less the one hlsm-par sets itself for every solve.
fn options_read(petsc: &Petsc) -> String {
    let read: Vec<String> = petsc
        .read_options()
        .unwrap_or_default()
        .into_iter()
        .filter(|o| o.split(" ").next() != Some(PRODUCT_CLEAR))
        .collect();
    if read.is_empty() {
        "none".into()
    } else {
        read.join(" ")
    }
}

/// PETSc's error codes for a value it refuses where it reads an option: a wrong or
/// out-of-range argument (62, 63), an unknown choice (83, as `PetscOptionsEnum` gives
/// it) or type (86), a factorization no package gives for the matrix (92:
/// `-mg_coarse_pc_type ilu` on a parallel coarse matrix, `-sub_pc_factor_mat_solver_type
/// bogus`), wrong user input (95).
pub const REFUSED_VALUE: [i32; 6] = [62, 63, 83, 86, 92, 95];

/// PETSc's error code for an operation an object's type does not have: bad input when
/// the operator is the assembled matrix (`-ksp_type qcg` with PC gamg, which has no
/// symmetric application), not with hlsm-par's block copy as the operator, whose
/// missing operations are hlsm-par's (`-mg_levels_pc_type eisenstat` in a fracture run).
const UNSUPPORTED: i32 = 56;

/// A failed solver set-up or solve as an error. Bad input when PETSc refused a value
/// that the start-up probe could not show it (an option of a multigrid level, a
/// sub-solver's, or one read only when the solver is applied, as `-pc_sor_its 0`): the
/// message lists the options PETSc had read, since PETSc's own does not name the option.
/// When `-pc_mg_levels` asked GAMG for more levels than it built, PETSc 3.18 fails on a
/// level with no operator ("a KSP that cannot provide" a vector), which depends on the
/// problem's size: the error says what to change.
/// `assembled` says whether the operator is the assembled matrix ([`UNSUPPORTED`]).
fn solver_error(petsc: &Petsc, e: crate::petsc::Error, assembled: bool) -> Error {
    let levels = petsc.option("-pc_mg_levels").ok().flatten();
    if let Some(n) = levels.filter(|_| e.message.contains("cannot provide one")) {
        return Error::Solve(format!(
            "{} (-pc_mg_levels {n}: GAMG built fewer levels on this problem, which PETSc 3.18 cannot take; ask for fewer or leave the option out)",
            e.message
        ));
    }
    let refused = REFUSED_VALUE.contains(&e.code) || (assembled && e.code == UNSUPPORTED);
    if !refused {
        return e.into();
    }
    Error::Input(format!(
        "PETSc options: {} (refused once the solver met the assembled system; the options PETSc read: {})",
        e.message,
        options_read(petsc)
    ))
}

/// The default solver under the PETSc options, with the guards' redirection.
fn solver<'p, C: Communicator>(
    petsc: &'p Petsc,
    problem: &Problem<'_, C>,
    model: &Model,
    a: &Matrix<'p>,
    notes: &mut Vec<String>,
) -> Result<Ksp<'p>, Error> {
    let mut ksp = Ksp::new(petsc, a, &DEFAULT_SOLVER)?;
    if problem.solver_guard {
        let explicit = petsc.has_option("-ksp_type")?;
        let decision = guards::krylov_for(model, &ksp.type_name()?, explicit);
        if let guards::KspDecision::DirectSolve { note } =
            crate::error::agree(problem.world, decision)?
        {
            ksp.use_mumps_lu()?;
            notes.push(note);
        }
    }
    Ok(ksp)
}

/// A converged solve's true relative residual may exceed the tolerance asked for by this
/// factor (the tolerance bounds the preconditioned residual: with CG + GAMG at rtol 1e-10
/// the true one measured 6e-11 to 1.1e-7 on the shipped scenes and the beam at 2.6e5
/// particles, growing with refinement), though never 1e-2, nor need it go below 1e-9.
/// It catches what is no solution at all, not a loose one.
pub const RESIDUAL_MARGIN: f64 = 1e6;

/// The largest true relative residual a solve with relative tolerance `rtol` may leave
/// (1e-2 for a tolerance that is not a number).
pub fn residual_bound(rtol: f64) -> f64 {
    (RESIDUAL_MARGIN * rtol).clamp(1e-9, 1e-2).min(1e-2)
}

/// The outcome, or the error a diverged solve is: PETSc's reason says it diverged, or
/// its true residual is past [`residual_bound`] (a solver stopped by its iteration count,
/// `preonly` with an iterative preconditioner, an infinite `-ksp_atol`).
fn converged(model: &Model, outcome: SolveOutcome) -> Result<SolveOutcome, Error> {
    let what = || {
        format!(
            "{} method: KSP {} with PC {}",
            model.method.name(),
            outcome.ksp_type,
            outcome.pc_type
        )
    };
    if !outcome.converged() {
        return Err(Error::Solve(format!(
            "{} diverged after {} iterations: {} (no result written)",
            what(),
            outcome.iterations,
            outcome.reason
        )));
    }
    let bound = residual_bound(outcome.rtol);
    // A NaN residual is no solution either.
    if outcome.true_residual.is_nan() || outcome.true_residual > bound {
        return Err(Error::Solve(format!(
            "{} stopped after {} iterations ({}) with a true relative residual of {:.3e}, above {bound:.0e} for -ksp_rtol {:e}: not a solution (no result written)",
            what(),
            outcome.iterations,
            outcome.reason,
            outcome.true_residual,
            outcome.rtol
        )));
    }
    Ok(outcome)
}

/// The owned rows of the distributed vector in physical units (undoing `scale`).
fn owned_solution(x: &Vector<'_>, scale: &scaling::DofScale) -> Result<Vec<f64>, Error> {
    let mut owned = x.read(|v| v.to_vec())?;
    scale.unknowns_to_physical(&mut owned);
    Ok(owned)
}

/// The solution of every local particle (owned, then ghosts from their owners) in
/// physical units.
pub fn local_solution<C: Communicator>(
    problem: &Problem<'_, C>,
    x: &Vector<'_>,
    scale: &scaling::DofScale,
) -> Result<Vec<f64>, Error> {
    let bs = scale.block_size();
    let mut dofs = owned_solution(x, scale)?;
    dofs.resize(problem.local.new.len() * bs, 0.0);
    problem.halo.update(problem.world, &mut dofs, bs);
    Ok(dofs)
}

#[cfg(test)]
mod tests {
    use super::{draws_on_x, index_limits, viewer_defect};
    use std::path::Path;

    #[test]
    fn draw_viewers_on_x_and_unwritable_viewer_files_are_found() {
        for x in ["draw", "draw::draw_lg", "draw:x", "draw:X:"] {
            assert!(draws_on_x(x), "{x}");
        }
        for not in ["ascii", ":draw.txt", "draw:image:m.ppm", "binary:draw"] {
            assert!(!draws_on_x(not), "{not}");
        }
        let e = viewer_defect("-mat_view", "ascii:/proc/x", Some(Path::new("results"))).unwrap();
        assert!(e.contains("folder /proc takes no new file"), "{e}");
        let e = viewer_defect(
            "-ksp_view_solution",
            "binary:/nonexistent-dir/x",
            Some(Path::new("results")),
        )
        .unwrap();
        assert!(e.contains("folder /nonexistent-dir does not exist"), "{e}");
        // A draw viewer's file is its third field for the drawing types that write one,
        // else a format.
        let e = viewer_defect(
            "-ksp_monitor",
            "draw:image:/proc/m.ppm",
            Some(Path::new("results")),
        )
        .unwrap();
        assert!(e.contains("folder /proc"), "{e}");
        assert_eq!(
            viewer_defect("-ksp_monitor", "draw::/proc", Some(Path::new("results"))),
            None
        );
        assert_eq!(
            viewer_defect("-ksp_monitor", "ascii:stdout", Some(Path::new("results"))),
            None
        );
        assert_eq!(
            viewer_defect("-ksp_view", ":/dev/stdout", Some(Path::new("results"))),
            None
        );
    }

    #[test]
    fn index_limits_refuse_what_petsc_indices_cannot_number() {
        assert!(index_limits(2_000_000, 60_000_000).is_ok());
        let past_32_bits = i32::MAX as usize + 1;
        for (dofs, entries) in [(past_32_bits, 0), (10, past_32_bits)] {
            let r = index_limits(dofs, entries);
            if cfg!(feature = "petsc64") {
                assert!(r.is_ok());
            } else {
                let e = r.unwrap_err();
                assert!(
                    e.contains("32-bit indices") && e.contains("--features petsc64"),
                    "{e}"
                );
            }
        }
    }
}
