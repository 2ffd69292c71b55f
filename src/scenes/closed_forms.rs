//! Closed-form solutions the shipped scenes are compared with. Each gives displacement
//! and/or stress `[sxx, syy, sxy]` at a point, where it has them.

use crate::fields::{Component, Quantity};
use crate::geom::{Point, MAX_MAGNITUDE};
use crate::methods::material::{Material, Plane};
use serde::Deserialize;

/// A closed form placed in the scene: its [`Form`] in its own frame, whose origin is at
/// `origin` of the scene's (`kind = "...", origin = [x, y]` in a scene file, `[0, 0]` if
/// not given). Each form's doc says where its frame puts the body: a scene whose body
/// lies elsewhere gives the origin, or the errors measured against the form are wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedForm {
    /// The form and its parameters.
    pub form: Form,
    /// Where the form's frame has its origin, in the scene's coordinates.
    pub origin: Point,
}

impl From<Form> for ClosedForm {
    fn from(form: Form) -> Self {
        ClosedForm {
            form,
            origin: [0.0, 0.0],
        }
    }
}

/// A table `{ kind = "...", origin = [x, y], ... }`: `origin` is taken out, the rest is
/// the form's.
impl<'de> Deserialize<'de> for ClosedForm {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let mut table = toml::Table::deserialize(d)?;
        let origin = match table.remove("origin") {
            Some(v) => super::strict::point(v)
                .map_err(|e| D::Error::custom(format!("origin: {}", e.message())))?,
            None => [0.0, 0.0],
        };
        let form = Form::deserialize(toml::Value::Table(table))
            .map_err(|e| D::Error::custom(e.message()))?;
        Ok(ClosedForm { form, origin })
    }
}

impl ClosedForm {
    /// Checks the parameters and the origin, naming the first bad one under `key`.
    pub fn check(&self, key: &str) -> Result<(), String> {
        if !self.origin.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "{key}.origin: {:?} must be two finite numbers",
                self.origin
            ));
        }
        self.form.check(key)
    }

    /// What the form gives: `[ux, uy]`, and the stress (so a traction).
    fn fields(&self) -> ([bool; 2], bool) {
        match self.form {
            Form::SimplySupportedBeam { .. } | Form::GriffithCrack { .. } => ([false, true], false),
            Form::Kirsch { .. } | Form::BrazilianDisc { .. } => ([false, false], true),
            Form::UniaxialTension { .. } | Form::Cantilever { .. } => ([true, true], true),
        }
    }

    /// Whether the form gives `quantity` (no strains: a closed form here is a
    /// displacement or a stress).
    pub fn gives(&self, quantity: Quantity) -> bool {
        let (displacement, stress) = self.fields();
        match quantity.component() {
            Component::Displacement(c) => displacement[c],
            Component::Stress(_) | Component::Traction => stress,
            Component::Strain(_) => false,
        }
    }

    /// The form's `kind` in a scene file.
    pub fn kind(&self) -> &'static str {
        match self.form {
            Form::SimplySupportedBeam { .. } => "simply_supported_beam",
            Form::Kirsch { .. } => "kirsch",
            Form::BrazilianDisc { .. } => "brazilian_disc",
            Form::GriffithCrack { .. } => "griffith_crack",
            Form::UniaxialTension { .. } => "uniaxial_tension",
            Form::Cantilever { .. } => "cantilever",
        }
    }

    /// Whether the form gives both displacement components everywhere: what a
    /// whole-field reference (the body's L2 error) needs.
    pub fn whole_field(&self) -> bool {
        self.fields().0 == [true, true]
    }

    /// `x` in the form's frame.
    fn local(&self, x: Point) -> Point {
        [x[0] - self.origin[0], x[1] - self.origin[1]]
    }

    /// Displacement `[ux, uy]` at `x` (`Form::displacement`).
    pub fn displacement(&self, x: Point, m: &Material) -> Option<[f64; 2]> {
        self.form.displacement(self.local(x), m)
    }

    /// Stress `[sxx, syy, sxy]` at `x` (`Form::stress`).
    pub fn stress(&self, x: Point) -> Option<[f64; 3]> {
        self.form.stress(self.local(x))
    }

    /// The value of `quantity` at `x`, if the closed form gives it (displacements and
    /// stresses; no strains).
    pub fn value(&self, quantity: Quantity, x: Point, m: &Material) -> Option<f64> {
        self.formula(quantity, x, m).filter(|v| v.is_finite())
    }

    /// Whether the closed form gives `quantity` at `x` but no finite number of
    /// magnitude at most [`MAX_MAGNITUDE`] (a load or size out of scale: the formula
    /// overflows, or the errors' sums of squares against it do).
    pub fn overflows(&self, quantity: Quantity, x: Point, m: &Material) -> bool {
        self.formula(quantity, x, m).is_some_and(out_of_scale)
    }

    fn formula(&self, quantity: Quantity, x: Point, m: &Material) -> Option<f64> {
        match quantity.component() {
            Component::Displacement(c) => self.displacement(x, m).map(|u| u[c]),
            Component::Stress(c) => self.stress(x).map(|s| s[c]),
            Component::Strain(_) | Component::Traction => None,
        }
    }

    /// Traction `sigma n` on a boundary with outward normal `n`, where the stress is known.
    pub fn traction(&self, x: Point, n: [f64; 2]) -> Option<[f64; 2]> {
        self.stress(x)
            .map(|s| [s[0] * n[0] + s[2] * n[1], s[2] * n[0] + s[1] * n[1]])
    }
}

/// Whether a closed form's value is no finite number of magnitude at most
/// [`MAX_MAGNITUDE`].
pub fn out_of_scale(v: f64) -> bool {
    !(v.is_finite() && v.abs() <= MAX_MAGNITUDE)
}

/// A named closed form with its parameters in its own frame (`kind = "..."` in a scene
/// file).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Form {
    /// Euler-Bernoulli deflection of a simply supported beam `[0, length]` of depth
    /// `height` under a central point `load` (downward positive): `uy` on the axis.
    SimplySupportedBeam {
        /// Span.
        length: f64,
        /// Depth.
        height: f64,
        /// Downward load.
        load: f64,
    },
    /// Kirsch: infinite plate with a hole of `radius` at the origin under remote
    /// tension `p` along x: the full stress field.
    Kirsch {
        /// Remote tension.
        p: f64,
        /// Hole radius.
        radius: f64,
    },
    /// Disc of `radius` under diametral point loads `load` (full disc) along y: stress
    /// by superposing two Flamant solutions and a uniform tension.
    BrazilianDisc {
        /// Radius.
        radius: f64,
        /// Diametral load (per unit thickness).
        load: f64,
    },
    /// Griffith crack of half-length `a` in an infinite plate under remote tension `p`
    /// normal to it: the opening `uy` of the upper face, `(2ap/E') sqrt(1 - (x/a)^2)`.
    GriffithCrack {
        /// Half-length.
        a: f64,
        /// Remote tension.
        p: f64,
    },
    /// Uniform tension `p` along x of a body held by rollers on x = 0 and y = 0:
    /// `ux = p x / E'`, `uy = -nu' p y / E'`.
    UniaxialTension {
        /// Tension.
        p: f64,
    },
    /// Timoshenko-Goodier cantilever `[0, length] x [-height/2, height/2]` with total
    /// force `force_y` on x = length as parabolic shear: exact displacement and stress.
    /// Its displacement on x = 0 is no clamp (it vanishes only at y = 0, and ux also at
    /// y = +-height/2): a scene prescribes it there.
    Cantilever {
        /// Length.
        length: f64,
        /// Depth.
        height: f64,
        /// Total end force in y (negative: downward).
        force_y: f64,
    },
}

/// A parameter and its name.
type Named<'a> = (&'a str, f64);

fn effective(m: &Material) -> (f64, f64) {
    match m.plane {
        Plane::Stress => (m.e, m.nu),
        Plane::Strain => (m.e / (1.0 - m.nu * m.nu), m.nu / (1.0 - m.nu)),
    }
}

impl Form {
    /// Checks the parameters, naming the first bad one under `key`: sizes must be
    /// finite and > 0, loads finite and nonzero (a zero load has a zero field, against
    /// which no relative error exists).
    pub fn check(&self, key: &str) -> Result<(), String> {
        let (sizes, loads): (&[Named], &[Named]) = match *self {
            Form::SimplySupportedBeam {
                length,
                height,
                load,
            } => (&[("length", length), ("height", height)], &[("load", load)]),
            Form::Kirsch { p, radius } => (&[("radius", radius)], &[("p", p)]),
            Form::BrazilianDisc { radius, load } => (&[("radius", radius)], &[("load", load)]),
            Form::GriffithCrack { a, p } => (&[("a", a)], &[("p", p)]),
            Form::UniaxialTension { p } => (&[], &[("p", p)]),
            Form::Cantilever {
                length,
                height,
                force_y,
            } => (
                &[("length", length), ("height", height)],
                &[("force_y", force_y)],
            ),
        };
        let bad = |name: &str, v: f64, want: &str| Err(format!("{key}.{name}: {v} must be {want}"));
        for &(name, v) in sizes {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "a finite length > 0");
            }
        }
        for &(name, v) in loads {
            if !(v.is_finite() && v != 0.0) {
                return bad(name, v, "a finite, nonzero load");
            }
        }
        Ok(())
    }

    /// Displacement `[ux, uy]` at `x` in the form's frame, where the closed form gives
    /// one (`None` for a component it does not give is signalled with NaN).
    fn displacement(&self, x: Point, m: &Material) -> Option<[f64; 2]> {
        let (e, nu) = effective(m);
        match *self {
            Form::SimplySupportedBeam {
                length,
                height,
                load,
            } => {
                let i = height.powi(3) / 12.0;
                let s = x[0].min(length - x[0]).max(0.0);
                Some([
                    f64::NAN,
                    -load * s * (3.0 * length * length - 4.0 * s * s) / (48.0 * e * i),
                ])
            }
            Form::UniaxialTension { p } => Some([p * x[0] / e, -nu * p * x[1] / e]),
            Form::GriffithCrack { a, p } => {
                let r = 1.0 - (x[0] / a).powi(2);
                Some([
                    f64::NAN,
                    if r > 0.0 {
                        2.0 * a * p / e * r.sqrt()
                    } else {
                        0.0
                    },
                ])
            }
            Form::Cantilever {
                length,
                height,
                force_y,
            } => {
                let (p, l, d) = (force_y, length, height);
                let i = d.powi(3) / 12.0;
                let (xx, y) = (x[0], x[1]);
                let ux = -p * y / (6.0 * e * i)
                    * ((6.0 * l - 3.0 * xx) * xx + (2.0 + nu) * (y * y - d * d / 4.0));
                let uy = p / (6.0 * e * i)
                    * (3.0 * nu * y * y * (l - xx)
                        + (4.0 + 5.0 * nu) * d * d * xx / 4.0
                        + (3.0 * l - xx) * xx * xx);
                Some([ux, uy])
            }
            _ => None,
        }
    }

    /// Stress `[sxx, syy, sxy]` at `x` in the form's frame, where the closed form gives
    /// it.
    fn stress(&self, x: Point) -> Option<[f64; 3]> {
        match *self {
            Form::Kirsch { p, radius } => {
                let r2 = x[0] * x[0] + x[1] * x[1];
                let (a2, a4) = (radius * radius / r2, radius.powi(4) / (r2 * r2));
                let th = x[1].atan2(x[0]);
                let (c2, s2) = ((2.0 * th).cos(), (2.0 * th).sin());
                let srr = p / 2.0 * (1.0 - a2) + p / 2.0 * (1.0 - 4.0 * a2 + 3.0 * a4) * c2;
                let stt = p / 2.0 * (1.0 + a2) - p / 2.0 * (1.0 + 3.0 * a4) * c2;
                let srt = -p / 2.0 * (1.0 + 2.0 * a2 - 3.0 * a4) * s2;
                Some(polar_to_cartesian(srr, stt, srt, th))
            }
            Form::BrazilianDisc { radius, load } => {
                let (r, xx, y) = (radius, x[0], x[1]);
                let d = 2.0 * r;
                let (r1, r2) = (xx * xx + (r - y).powi(2), xx * xx + (r + y).powi(2));
                let k = -2.0 * load / std::f64::consts::PI;
                let sxx =
                    k * (xx * xx * (r - y) / (r1 * r1) + xx * xx * (r + y) / (r2 * r2) - 1.0 / d);
                let syy = k * ((r - y).powi(3) / (r1 * r1) + (r + y).powi(3) / (r2 * r2) - 1.0 / d);
                let sxy =
                    -k * (xx * (r - y).powi(2) / (r1 * r1) - xx * (r + y).powi(2) / (r2 * r2));
                Some([sxx, syy, sxy])
            }
            Form::UniaxialTension { p } => Some([p, 0.0, 0.0]),
            Form::Cantilever {
                length,
                height,
                force_y,
            } => {
                let i = height.powi(3) / 12.0;
                Some([
                    -force_y * (length - x[0]) * x[1] / i,
                    0.0,
                    force_y / (2.0 * i) * (height * height / 4.0 - x[1] * x[1]),
                ])
            }
            _ => None,
        }
    }
}

fn polar_to_cartesian(srr: f64, stt: f64, srt: f64, th: f64) -> [f64; 3] {
    let (c, s) = (th.cos(), th.sin());
    [
        srr * c * c + stt * s * s - 2.0 * srt * s * c,
        srr * s * s + stt * c * c + 2.0 * srt * s * c,
        (srr - stt) * s * c + srt * (c * c - s * s),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: Material = Material {
        e: 3e7,
        nu: 0.3,
        plane: Plane::Stress,
    };

    #[test]
    fn each_form_gives_what_its_formula_has() {
        use crate::names::Named;
        let forms = [
            (
                Form::SimplySupportedBeam {
                    length: 10.0,
                    height: 2.0,
                    load: 1.0,
                },
                [3.0, 0.0],
            ),
            (
                Form::Kirsch {
                    p: 1.0,
                    radius: 1.0,
                },
                [3.0, 1.0],
            ),
            (
                Form::BrazilianDisc {
                    radius: 10.0,
                    load: 1.0,
                },
                [1.0, 2.0],
            ),
            (Form::GriffithCrack { a: 1.0, p: 1.0 }, [0.3, 0.0]),
            (Form::UniaxialTension { p: 1.0 }, [2.0, 1.0]),
            (
                Form::Cantilever {
                    length: 10.0,
                    height: 2.0,
                    force_y: -1.0,
                },
                [3.0, 0.5],
            ),
        ];
        for (form, x) in forms {
            let c = ClosedForm::from(form);
            for &(q, name) in Quantity::NAMES {
                let has = match q {
                    Quantity::Traction => c.traction(x, [1.0, 0.0]).is_some(),
                    _ => c.value(q, x, &M).is_some(),
                };
                assert_eq!(c.gives(q), has, "{} {name}", c.kind());
            }
            // The kind is the scene file's (only the parameters are missing).
            let e = toml::from_str::<ClosedForm>(&format!("kind = \"{}\"", c.kind()))
                .unwrap_err()
                .to_string();
            assert!(e.contains("missing field"), "{}: {e}", c.kind());
        }
    }

    #[test]
    fn kirsch_on_the_symmetry_line_is_the_formulation_s() {
        let k = ClosedForm::from(Form::Kirsch {
            p: 1e6,
            radius: 10.0,
        });
        for y in [10.0f64, 15.0, 40.0] {
            let expect = 1e6 * (1.0 + 100.0 / (2.0 * y * y) + 3.0 * 1e4 / (2.0 * y.powi(4)));
            let s = k.stress([0.0, y]).unwrap();
            assert!((s[0] - expect).abs() < 1e-6, "{y}: {} vs {expect}", s[0]);
            assert!(s[2].abs() < 1e-6);
        }
        // 3p at the hole; remote field is the uniaxial tension.
        assert!((k.stress([0.0, 10.0]).unwrap()[0] - 3e6).abs() < 1e-6);
        let far = k.stress([1e5, 3e4]).unwrap();
        assert!(
            (far[0] - 1e6).abs() < 1.0 && far[1].abs() < 1.0 && far[2].abs() < 1.0,
            "{far:?}"
        );
        // Traction-free hole: sigma n = 0 with n radial.
        let x = [10.0 * 0.6, 10.0 * 0.8];
        let t = k.traction(x, [0.6, 0.8]).unwrap();
        assert!(t[0].abs() < 1e-6 && t[1].abs() < 1e-6);
    }

    #[test]
    fn brazilian_disc_is_uniform_tension_on_the_loaded_diameter_and_free_on_the_rim() {
        let b = ClosedForm::from(Form::BrazilianDisc {
            radius: 50.0,
            load: 1e3,
        });
        for y in [-30.0, 0.0, 20.0] {
            let s = b.stress([0.0, y]).unwrap();
            assert!((s[0] - 2e3 / (std::f64::consts::PI * 100.0)).abs() < 1e-9);
        }
        let th = 0.7f64;
        let (c, s) = (th.cos(), th.sin());
        let t = b.traction([50.0 * c, 50.0 * s], [c, s]).unwrap();
        assert!(t[0].abs() < 1e-9 && t[1].abs() < 1e-9, "{t:?}");
        // The centre is compressed along the load: syy = -6P / (pi D).
        let s0 = b.stress([0.0, 0.0]).unwrap();
        assert!((s0[1] + 6e3 / (std::f64::consts::PI * 100.0)).abs() < 1e-9);
        // Equilibrium off the axes, by central differences: div sigma = 0 (a sign of
        // sxy passed the checks above).
        let h = 1e-3;
        for x in [[7.0, 12.0], [-20.0, -5.0], [30.0, 25.0]] {
            let at = |dx: f64, dy: f64| b.stress([x[0] + dx, x[1] + dy]).unwrap();
            let d = |c: usize, (dx, dy): (f64, f64)| (at(dx, dy)[c] - at(-dx, -dy)[c]) / (2.0 * h);
            let fx = d(0, (h, 0.0)) + d(2, (0.0, h));
            let fy = d(2, (h, 0.0)) + d(1, (0.0, h));
            let scale = d(0, (h, 0.0)).abs() + d(2, (0.0, h)).abs() + d(1, (0.0, h)).abs();
            assert!(
                fx.abs() < 1e-6 * scale && fy.abs() < 1e-6 * scale,
                "{x:?}: {fx} {fy}"
            );
        }
    }

    #[test]
    fn cantilever_satisfies_its_boundary_conditions_and_equilibrium() {
        let c = ClosedForm::from(Form::Cantilever {
            length: 48.0,
            height: 12.0,
            force_y: -1000.0,
        });
        // Total end shear equals the force (Simpson's rule is exact for the parabola).
        let f = |y: f64| c.stress([48.0, y]).unwrap()[2];
        let total = 12.0 / 6.0 * (f(-6.0) + 4.0 * f(0.0) + f(6.0));
        assert!((total + 1000.0).abs() < 1e-9);
        // Free top and bottom faces.
        assert!(c.stress([10.0, 6.0]).unwrap()[2].abs() < 1e-12);
        // Strain from finite differences of the displacement matches the stress (plane stress).
        let (x, h) = ([20.0, 2.0], 1e-4);
        let u = |p: Point| c.displacement(p, &M).unwrap();
        let exx = (u([x[0] + h, x[1]])[0] - u([x[0] - h, x[1]])[0]) / (2.0 * h);
        let gxy = (u([x[0], x[1] + h])[0] - u([x[0], x[1] - h])[0]) / (2.0 * h)
            + (u([x[0] + h, x[1]])[1] - u([x[0] - h, x[1]])[1]) / (2.0 * h);
        let s = c.stress(x).unwrap();
        assert!((exx - s[0] / M.e).abs() < 1e-9 * (s[0] / M.e).abs().max(1e-12));
        assert!((gxy - s[2] * 2.0 * (1.0 + M.nu) / M.e).abs() < 1e-6 * (s[2] / M.e).abs());
        // Fixed end: the origin does not move.
        assert_eq!(u([0.0, 0.0]), [0.0, 0.0]);
    }

    #[test]
    fn beam_and_crack_profiles() {
        let b = ClosedForm::from(Form::SimplySupportedBeam {
            length: 60.0,
            height: 6.0,
            load: 2e3,
        });
        let m = Material {
            e: 1e9,
            nu: 0.2,
            plane: Plane::Stress,
        };
        assert!((b.value(Quantity::Uy, [30.0, 0.0], &m).unwrap() + 5e-4).abs() < 1e-15);
        assert_eq!(b.value(Quantity::Uy, [0.0, 0.0], &m), Some(-0.0));
        assert_eq!(b.value(Quantity::Ux, [3.0, 0.0], &m), None);
        let g = ClosedForm::from(Form::GriffithCrack { a: 20.0, p: 1e6 });
        assert!((g.value(Quantity::Uy, [0.0, 0.0], &m).unwrap() - 0.04).abs() < 1e-15);
        assert_eq!(g.value(Quantity::Uy, [25.0, 0.0], &m), Some(0.0));
        let t = ClosedForm::from(Form::UniaxialTension { p: 2.0 });
        let strain = Material {
            e: 10.0,
            nu: 0.25,
            plane: Plane::Strain,
        };
        // Plane strain: exx = p (1 - nu^2) / E, eyy = -p nu (1 + nu) / E.
        assert!(
            (t.value(Quantity::Ux, [1.0, 0.0], &strain).unwrap() - 2.0 * (1.0 - 0.0625) / 10.0)
                .abs()
                < 1e-15
        );
        assert!(
            (t.value(Quantity::Uy, [0.0, 1.0], &strain).unwrap() + 2.0 * 0.25 * 1.25 / 10.0).abs()
                < 1e-15
        );
    }

    #[test]
    fn an_origin_moves_the_form_and_is_read_strictly() {
        let read = |text: &str| -> Result<ClosedForm, String> {
            let table: toml::Table = text.parse().map_err(|e: toml::de::Error| e.to_string())?;
            ClosedForm::deserialize(toml::Value::Table(table)).map_err(|e| e.message().to_string())
        };
        let moved = read("kind = \"uniaxial_tension\"\np = 2.0\norigin = [1.0, -3.0]").unwrap();
        assert_eq!(moved.origin, [1.0, -3.0]);
        let here = ClosedForm::from(Form::UniaxialTension { p: 2.0 });
        for x in [[1.0, -3.0], [2.5, 0.5]] {
            let shifted = [x[0] - 1.0, x[1] + 3.0];
            assert_eq!(moved.displacement(x, &M), here.displacement(shifted, &M));
        }
        assert_eq!(moved.displacement([1.0, -3.0], &M), Some([0.0, 0.0]));
        let kirsch = read("kind = \"kirsch\"\np = 1.0\nradius = 1.0\norigin = [5.0, 0.0]").unwrap();
        assert_eq!(
            kirsch.stress([5.0, 2.0]),
            ClosedForm::from(kirsch.form.clone()).stress([0.0, 2.0])
        );
        assert_eq!(read("kind = \"uniaxial_tension\"\np = 2.0").unwrap(), here);
        let three = read("kind = \"uniaxial_tension\"\np = 2.0\norigin = [1.0, 2.0, 3.0]");
        assert!(three
            .unwrap_err()
            .contains("origin: invalid length 3, expected an array of length 2"));
        let word = read("kind = \"uniaxial_tension\"\np = 2.0\norigin = \"here\"");
        assert!(word.unwrap_err().starts_with("origin: "));
        let unknown = read("kind = \"uniaxial_tension\"\np = 2.0\nat = [1.0, 2.0]");
        assert!(unknown.unwrap_err().contains("unknown field `at`"));
        let inf = ClosedForm {
            origin: [f64::INFINITY, 0.0],
            ..here
        };
        assert!(inf
            .check("reference")
            .unwrap_err()
            .starts_with("reference.origin"));
        // Only the forms of both components make a whole-field reference.
        for (text, whole) in [
            ("kind = \"kirsch\"\np = 1.0\nradius = 1.0", false),
            ("kind = \"griffith_crack\"\na = 1.0\np = 1.0", false),
            ("kind = \"uniaxial_tension\"\np = 1.0", true),
        ] {
            assert_eq!(read(text).unwrap().whole_field(), whole, "{text}");
        }
    }
}
