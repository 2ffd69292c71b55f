//! Solver presets (`--solver`): named PETSc option sets, inserted before the command
//! line's PETSc options, which therefore still override them.

/// A solver preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// CG with PETSc's smoothed-aggregation AMG (the default).
    Gamg,
    /// CG with hypre's BoomerAMG, nodal coarsening for the block size (2 or 4). (Adding
    /// `-pc_hypre_boomeramg_vec_interp_variant 3` crashed hypre on 2 ranks here, at
    /// random: not in the preset.)
    Hypre,
    /// CG with Trilinos ML, on the near-null space hlsm-par attaches.
    Ml,
    /// MUMPS LU, a direct solve.
    Mumps,
    /// CG with point Jacobi (a baseline).
    Jacobi,
}

impl crate::names::Named for Solver {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Solver::Gamg, "gamg"),
        (Solver::Hypre, "hypre"),
        (Solver::Ml, "ml"),
        (Solver::Mumps, "mumps"),
        (Solver::Jacobi, "jacobi"),
    ];
}

crate::deserialize_named!(Solver);

/// Each preset's PETSc options.
const OPTIONS: &[(Solver, &[&str])] = &[
    (
        Solver::Gamg,
        &[
            "-ksp_type",
            "cg",
            "-pc_type",
            "gamg",
            "-pc_gamg_threshold",
            "0.01",
        ],
    ),
    (
        Solver::Hypre,
        &[
            "-ksp_type",
            "cg",
            "-pc_type",
            "hypre",
            "-pc_hypre_type",
            "boomeramg",
            "-pc_hypre_boomeramg_nodal_coarsen",
            "6",
        ],
    ),
    (
        Solver::Ml,
        &[
            "-ksp_type",
            "cg",
            "-pc_type",
            "ml",
            "-pc_ml_nullspace",
            "user",
        ],
    ),
    (
        Solver::Mumps,
        &[
            "-ksp_type",
            "preonly",
            "-pc_type",
            "lu",
            "-pc_factor_mat_solver_type",
            "mumps",
        ],
    ),
    (
        Solver::Jacobi,
        &[
            "-ksp_type",
            "cg",
            "-pc_type",
            "jacobi",
            "-ksp_max_it",
            "100000",
        ],
    ),
];

impl Solver {
    /// The PETSc options of the preset.
    pub fn options(self) -> &'static [&'static str] {
        OPTIONS
            .iter()
            .find(|(s, _)| *s == self)
            .map(|(_, o)| *o)
            .expect("every preset has its options")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::names::Named;

    #[test]
    fn every_preset_is_options_in_pairs_naming_a_krylov_method_and_a_preconditioner() {
        for &(s, _) in Solver::NAMES {
            let o = s.options();
            assert!(o.len() % 2 == 0, "{s:?}");
            assert!(o
                .chunks(2)
                .all(|p| p[0].starts_with('-') && !p[1].starts_with('-')));
            assert!(o.contains(&"-ksp_type") && o.contains(&"-pc_type"), "{s:?}");
        }
        assert_eq!(Solver::parse("mumps"), Some(Solver::Mumps));
    }
}
