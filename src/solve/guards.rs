//! Guards before a solve: systems that the chosen solver cannot handle are redirected
//! or refused with the cause and the remedy.

use crate::error::Error;
use crate::methods::material::Plane;
use crate::methods::{spectrum, Method, Model};
use crate::names::Named;

/// What to do about the solver.
#[derive(Clone, Debug, PartialEq)]
pub enum KspDecision {
    /// Solve as configured.
    Keep,
    /// Solve with MUMPS LU instead; the note says why.
    DirectSolve {
        /// The note for the output.
        note: String,
    },
}

fn nu_limit(plane: Plane) -> &'static str {
    match plane {
        Plane::Stress => "1/3 in plane stress",
        Plane::Strain => "1/4 in plane strain",
    }
}

/// CG needs a positive definite matrix. With `ks < 0` the lattice models' piece matrices
/// are indefinite, and CG fails (DIVERGED_INDEFINITE_MAT), as do MINRES and at times
/// GMRES with GAMG (`hlsm-par study stability`): the default CG is replaced by MUMPS LU;
/// a CG the user asked for (`explicit`) is refused.
///
/// hlsm with springs fitted per triangle (`--calibration triangle`) has negative springs
/// wherever a triangle is far from equilateral; its enrichment block then makes the
/// matrix indefinite (measured: CG fails on plate_hole), so it is treated alike.
pub fn krylov_for(model: &Model, ksp_type: &str, explicit: bool) -> Result<KspDecision, Error> {
    let lattice = model.method.has_springs();
    let fitted = model.calibration == crate::methods::calibration::Calibration::Triangle
        && matches!(model.method, Method::Hlsm(_));
    // lsm with fitted springs is the CST where a triangle fits exactly, but its
    // least-squares half cells go indefinite where the lattice's ks does (measured at
    // nu = 0.49, plane strain): the lattice's ks still decides.
    let negative = model.springs.ks < 0.0;
    if !lattice || !(negative || fitted) || ksp_type != "cg" {
        return Ok(KspDecision::Keep);
    }
    let cause = if fitted {
        "hlsm with springs fitted per triangle (--calibration triangle) has negative springs in the triangles far from equilateral: its matrix can be indefinite and CG needs a positive definite one".to_string()
    } else {
        format!(
            "ks = {:.4e} < 0 (nu = {} > {}): the {} matrix can be indefinite and CG needs a positive definite one",
            model.springs.ks,
            model.material.nu,
            nu_limit(model.material.plane),
            model.method.name()
        )
    };
    if explicit {
        let other = if fitted {
            "--calibration lattice"
        } else {
            "nu below the limit"
        };
        return Err(Error::Input(format!(
            "{cause}; use -ksp_type gmres (or -ksp_type preonly -pc_type lu -pc_factor_mat_solver_type mumps), or {other}"
        )));
    }
    Ok(KspDecision::DirectSolve {
        note: format!(
            "{cause}: CG+GAMG replaced by MUMPS LU (choose another solver with -ksp_type)"
        ),
    })
}

/// hlsm layouts whose sub springs coincide (a, c, or one sub spring) leave spurious
/// zero-energy modes in every triangle, and hlsm with springs fitted per triangle has
/// negative-energy modes where a fitted spring is negative: refused unless `allowed`,
/// else noted.
pub fn spurious_modes(model: &Model, allowed: bool) -> Result<Option<String>, Error> {
    let Method::Hlsm(s) = model.method else {
        return Ok(None);
    };
    if model.calibration == crate::methods::calibration::Calibration::Triangle {
        let cause = "hlsm with springs fitted per triangle (--calibration triangle) has negative-energy modes in every triangle with a negative fitted spring (the enrichment rides on those springs): the system is indefinite and its results can be far off (plate_hole on structure b: sxx at the hole 240 times the closed form)";
        return if allowed {
            Ok(Some(format!(
                "{cause} (run anyway, as --allow-spurious-modes asks)"
            )))
        } else {
            Err(Error::Input(format!(
                "{cause}; use --calibration lattice, or --allow-spurious-modes to run it anyway"
            )))
        };
    }
    let n = spectrum::layout_spurious_modes(model.method);
    if n == 0 {
        return Ok(None);
    }
    let cause = format!(
        "hlsm layout {} with {} sub spring(s) per piece leaves {n} spurious zero-energy mode(s) in every triangle (its sub springs coincide, docs/formulation.md, trap 2); the system can be singular or unstable, as the paper saw with layout c on crack_plate",
        s.layout.name(),
        s.count
    );
    if allowed {
        Ok(Some(format!(
            "{cause} (run anyway, as --allow-spurious-modes asks)"
        )))
    } else {
        Err(Error::Input(format!("{cause}; use --layout b or d with 2 or more sub springs, or --allow-spurious-modes to run it anyway")))
    }
}

/// The preconditioners that split each rank's rows into blocks: the PC, its option for
/// the total count and its option for the count per rank (which wins). Both deal a total
/// out as [`blocks_here`] does; a block without a row failed on the rank
/// concerned (bjacobi: "Too many blocks given") or never finished (asm: 1000 subdomains
/// on a rank of 317 block rows ran past 120 s).
pub const BLOCK_COUNTS: [(&str, &str, &str); 2] = [
    ("bjacobi", "-pc_bjacobi_blocks", "-pc_bjacobi_local_blocks"),
    ("asm", "-pc_asm_blocks", "-pc_asm_local_blocks"),
];

/// Block Jacobi's blocks (or additive Schwarz's subdomains) on rank `rank` of `ranks`,
/// from a total count (`-pc_bjacobi_blocks`) or a count per rank
/// (`-pc_bjacobi_local_blocks`), as PETSc 3.18 deals them out: a total of at least one
/// per rank is split evenly, the first ranks taking one more. A total below the ranks
/// makes blocks that span ranks (PETSc's other rule): `None`.
pub fn blocks_here(
    total: Option<usize>,
    local: Option<usize>,
    ranks: usize,
    rank: usize,
) -> Option<usize> {
    match (local, total) {
        (Some(n), _) => Some(n),
        (None, Some(n)) if n >= ranks => Some(n / ranks + usize::from(n % ranks > rank)),
        _ => None,
    }
}

/// Bad input if [`BLOCK_COUNTS`] would give this rank more blocks than its `block_rows`
/// (a block without a row failed or hung PETSc on that rank alone).
pub fn blocks_fit(option: &str, blocks: usize, block_rows: usize) -> Result<(), Error> {
    if blocks <= block_rows {
        return Ok(());
    }
    Err(Error::Input(format!(
        "PETSc option {option}: {blocks} blocks on a rank with {block_rows} block rows (each block needs one; give at most the smallest part's rows per rank)"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::hlsm::{Layout, SubSprings};
    use crate::methods::material::Material;

    fn model(method: Method, nu: f64, plane: Plane) -> Model {
        Model::new(method, Material { e: 1.0, nu, plane }, 3.0)
    }

    #[test]
    fn cg_on_negative_shear_springs_is_redirected_or_refused() {
        let h = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        assert_eq!(
            krylov_for(&model(h, 0.3, Plane::Stress), "cg", false).unwrap(),
            KspDecision::Keep
        );
        match krylov_for(&model(h, 0.45, Plane::Stress), "cg", false).unwrap() {
            KspDecision::DirectSolve { note } => {
                assert!(
                    note.contains("nu = 0.45 > 1/3 in plane stress")
                        && note.contains("replaced by MUMPS LU")
                );
            }
            other => panic!("{other:?}"),
        }
        let e = krylov_for(&model(Method::Lsm, 0.3, Plane::Strain), "cg", true).unwrap_err();
        assert!(
            e.to_string().contains("1/4 in plane strain")
                && e.to_string().contains("-ksp_type gmres")
        );
        assert_eq!(
            krylov_for(&model(h, 0.45, Plane::Stress), "minres", true).unwrap(),
            KspDecision::Keep
        );
        assert_eq!(
            krylov_for(&model(Method::Fem, 0.45, Plane::Stress), "cg", true).unwrap(),
            KspDecision::Keep
        );
    }

    #[test]
    fn coinciding_sub_springs_are_refused_unless_allowed() {
        let c = model(
            Method::Hlsm(SubSprings {
                layout: Layout::C,
                count: 2,
            }),
            0.2,
            Plane::Stress,
        );
        assert!(spurious_modes(&c, false)
            .unwrap_err()
            .to_string()
            .contains("--layout b or d"));
        assert!(spurious_modes(&c, true)
            .unwrap()
            .unwrap()
            .contains("1 spurious"));
        let d = model(
            Method::Hlsm(SubSprings {
                layout: Layout::D,
                count: 2,
            }),
            0.2,
            Plane::Stress,
        );
        assert_eq!(spurious_modes(&d, false).unwrap(), None);
    }

    #[test]
    fn fitted_springs_change_the_verdict() {
        use crate::methods::calibration::Calibration::Triangle;
        let h = Method::Hlsm(SubSprings {
            layout: Layout::D,
            count: 2,
        });
        // lsm with fitted springs is the CST: definite whatever the lattice's ks.
        let lsm = model(Method::Lsm, 0.2, Plane::Stress).calibrated(Triangle);
        assert_eq!(krylov_for(&lsm, "cg", true).unwrap(), KspDecision::Keep);
        let high = model(Method::Lsm, 0.45, Plane::Stress).calibrated(Triangle);
        assert!(
            krylov_for(&high, "cg", true).is_err(),
            "as with the lattice's springs"
        );
        // hlsm with fitted springs can be indefinite at any nu.
        let fitted = model(h, 0.2, Plane::Stress).calibrated(Triangle);
        assert!(matches!(
            krylov_for(&fitted, "cg", false).unwrap(),
            KspDecision::DirectSolve { .. }
        ));
        let e = krylov_for(&fitted, "cg", true).unwrap_err().to_string();
        assert!(e.contains("--calibration lattice"), "{e}");
        // And it is refused unless asked for.
        let e = spurious_modes(&fitted, false).unwrap_err().to_string();
        assert!(
            e.contains("negative-energy modes") && e.contains("--allow-spurious-modes"),
            "{e}"
        );
        assert!(spurious_modes(&fitted, true).unwrap().is_some());
    }

    #[test]
    fn block_jacobi_deals_its_blocks_out_as_petsc_does() {
        // 5 blocks on 2 ranks: 3 and 2.
        assert_eq!(blocks_here(Some(5), None, 2, 0), Some(3));
        assert_eq!(blocks_here(Some(5), None, 2, 1), Some(2));
        assert_eq!(blocks_here(Some(4), None, 4, 3), Some(1));
        // Fewer blocks than ranks, or none given: not dealt per rank.
        assert_eq!(blocks_here(Some(1), None, 2, 0), None);
        assert_eq!(blocks_here(None, None, 2, 0), None);
        // A count per rank wins.
        assert_eq!(blocks_here(Some(8), Some(2), 2, 1), Some(2));
        assert!(blocks_fit("-pc_bjacobi_blocks 6", 3, 3).is_ok());
        let e = blocks_fit("-pc_bjacobi_blocks 8", 4, 3).unwrap_err();
        assert!(
            e.to_string()
                .contains("4 blocks on a rank with 3 block rows"),
            "{e}"
        );
    }
}
