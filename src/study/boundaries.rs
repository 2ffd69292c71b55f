//! `study boundaries`: the lattice models where a boundary cuts the lattice rows. For
//! plate_hole, brazilian_disc and tension_square, every method with each spring
//! calibration, lattice orientation and (hlsm) strain recovery, at three lattice sizes:
//! sxx along x = 0, the headline value, the boundary traction and the displacement error.

use super::Study;
use crate::error::Error;
use crate::fields::Recovery;
use crate::io::chart::{Chart, Series};
use crate::io::summary::RunSummary;
use crate::methods::calibration::Calibration;
use crate::methods::{Kind, Method};
use crate::names::Named;
use crate::scenes::file::Overrides;

/// The scenes, their lattice sizes (full, quick).
const SCENES: [(&str, [f64; 3], [f64; 2]); 3] = [
    ("plate_hole", [2.0, 1.0, 0.5], [4.0, 2.0]),
    ("brazilian_disc", [2.0, 1.0, 0.5], [4.0, 2.0]),
    ("tension_square", [2.0, 1.0, 0.5], [4.0, 2.0]),
];

/// Lattice orientations: today's rows, and rows along x = 0.
const ANGLES: [f64; 2] = [0.0, -90.0];

/// One variant of a method.
#[derive(Clone, Copy, Debug)]
struct Variant {
    kind: Kind,
    calibration: Calibration,
    angle: f64,
    recovery: Recovery,
}

impl Variant {
    fn name(&self) -> String {
        let mut n = format!(
            "{} {} {}",
            self.kind.name(),
            self.calibration.name(),
            if self.angle == 0.0 {
                "rows-x"
            } else {
                "rows-y"
            }
        );
        if self.kind == Kind::Hlsm {
            n += &format!(" {}", self.recovery.name());
        }
        n
    }

    fn overrides(&self, size: f64) -> Overrides {
        Overrides {
            lattice_size: Some(size),
            lattice_angle: Some(self.angle),
            calibration: Some(self.calibration),
            recovery: Some(self.recovery),
            ..Default::default()
        }
    }
}

/// fem with each orientation; lsm with each calibration and orientation; hlsm with
/// each calibration, orientation and recovery (fem and lsm strains are constant per
/// triangle: one recovery).
fn variants() -> Vec<Variant> {
    let mut out = Vec::new();
    for angle in ANGLES {
        let v = |kind, calibration, recovery| Variant {
            kind,
            calibration,
            angle,
            recovery,
        };
        out.push(v(Kind::Fem, Calibration::Lattice, Recovery::Centroid));
        for c in [Calibration::Lattice, Calibration::Triangle] {
            out.push(v(Kind::Lsm, c, Recovery::Centroid));
            for r in [Recovery::Centroid, Recovery::Particle, Recovery::Linear] {
                out.push(v(Kind::Hlsm, c, r));
            }
        }
    }
    out
}

/// What the study reads off a run.
fn probe_error(r: &RunSummary, name: &str) -> Option<f64> {
    r.probes
        .iter()
        .find(|p| p.name == name)
        .and_then(|p| p.rel_l2_error)
}

/// The displacement error of a run: its first displacement probe with a reference.
fn displacement_error(r: &RunSummary) -> Option<f64> {
    r.probes
        .iter()
        .filter(|p| matches!(crate::names::Named::name(p.quantity), "ux" | "uy"))
        .find_map(|p| p.rel_l2_error)
}

/// The traction error of a run: its windowed traction probe, else any traction probe.
fn traction_error(r: &RunSummary) -> Option<f64> {
    let traction: Vec<_> = r
        .probes
        .iter()
        .filter(|p| p.quantity == crate::fields::Quantity::Traction)
        .collect();
    traction
        .iter()
        .find(|p| p.name.contains("window"))
        .or(traction.first())
        .and_then(|p| p.rel_l2_error)
}

/// The study.
pub fn boundaries(s: &mut Study<'_, '_>) -> Result<(), Error> {
    s.say(
        "Each scene at three lattice sizes (two in the quick version); every method with the paper's spring calibration (`lattice`) \
         and springs fitted per triangle (`triangle`), lattice rows along x (`rows-x`, angle 0) and along \
         x = 0 (`rows-y`, angle -90), and hlsm's strain evaluated at the triangle centroid, at the particle \
         and from the linear part. Errors: sxx along x = 0 (L2 against the closed form), the headline, the \
         boundary traction (tension_square's left edge, windowed) and the scene's displacement probe.\n",
    );
    // hlsm with fitted springs is unstable: measured here on purpose.
    s.options.allow_spurious_modes = true;
    let mut rows = Vec::new();
    for (scene, full, quick) in SCENES {
        let sizes: Vec<f64> = if s.quick {
            quick.to_vec()
        } else {
            full.to_vec()
        };
        let mut runs: Vec<(Variant, Vec<RunSummary>)> = Vec::new();
        for v in variants() {
            let mut rs = Vec::new();
            for &h in &sizes {
                let prep = s.prepare(scene, &v.overrides(h))?;
                let method = Method::new(v.kind, super::HLSM_SUBSPRINGS);
                rs.extend(s.solve(&prep, method)?);
            }
            runs.push((v, rs));
        }
        if s.root() {
            rows.extend(scene_report(s, scene, &runs)?);
        }
    }
    s.csv(
        "boundaries",
        "scene,method,calibration,orientation,recovery,lattice_size,particles,sxx_x0_l2,headline_error,traction_error,displacement_error",
        &rows,
    )
}

/// One scene's chart and table (rank 0); its CSV rows.
fn scene_report(
    s: &mut Study<'_, '_>,
    scene: &str,
    runs: &[(Variant, Vec<RunSummary>)],
) -> Result<Vec<String>, Error> {
    let opt = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
    let pct = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{:.2} %", 100.0 * x));
    let mut rows = Vec::new();
    let mut series = Vec::new();
    let mut table = vec![
        format!("## {scene}\n"),
        "| variant | sxx x = 0 (L2), coarse to fine | headline | traction | displacement |".into(),
        "|---|---|---|---|---|".into(),
    ];
    for (k, (v, rs)) in runs.iter().enumerate() {
        let sxx: Vec<Option<f64>> = rs.iter().map(|r| probe_error(r, "sxx_x0")).collect();
        series.push(
            Series::line(
                &v.name(),
                rs.iter()
                    .zip(&sxx)
                    .filter_map(|(r, e)| e.map(|e| (r.mean_bond_length, e)))
                    .collect(),
            )
            .colored(k % 8)
            .shaped(k / 8),
        );
        let finest = rs.last();
        table.push(format!(
            "| {} | {} | {} | {} | {} |",
            v.name(),
            sxx.iter().map(|e| pct(*e)).collect::<Vec<_>>().join(", "),
            pct(finest.and_then(|r| r.headline.as_ref().map(|h| h.rel_error.abs()))),
            pct(finest.and_then(traction_error)),
            pct(finest.and_then(displacement_error)),
        ));
        for r in rs {
            rows.push(format!(
                "{scene},{},{},{},{},{},{},{},{},{},{}",
                v.kind.name(),
                v.calibration.name(),
                v.angle,
                v.recovery.name(),
                r.mean_bond_length,
                r.particles,
                opt(probe_error(r, "sxx_x0")),
                opt(r.headline.as_ref().map(|h| h.rel_error)),
                opt(traction_error(r)),
                opt(displacement_error(r)),
            ));
        }
    }
    s.chart(
        &format!("{scene}_boundaries"),
        &Chart {
            title: format!("{scene}: sxx along x = 0, L2 error against the closed form"),
            x_label: "mean bond length".into(),
            y_label: "relative L2 error".into(),
            log_x: true,
            log_y: true,
            series,
        },
    )?;
    table.push("\n(headline, traction and displacement errors on the finest lattice)\n".into());
    s.say(&table.join("\n"));
    Ok(rows)
}
