//! What is shown to people: numbers as written, or with significant digits whatever the
//! unit of length (a fixed number of decimals showed a micrometre lattice's bonds as
//! `0.0000` and a large body's as a hundred digits), and whether a progress bar can be
//! drawn.

use std::io::IsTerminal;

/// Whether a progress bar takes the place of progress lines: standard error, where
/// indicatif draws it, and standard output, where the lines would go, are terminals.
/// Standard output alone says too little: mpirun gives its ranks a pseudo-terminal there
/// even when its own output goes to a file, and a bar drawn to nowhere swallowed every
/// progress line of such a run.
pub fn bar_drawable() -> bool {
    std::io::stderr().is_terminal() && std::io::stdout().is_terminal()
}

/// A number as a user would write it, every digit kept (messages that echo an input):
/// plain for ordinary magnitudes, else with an exponent (`1e300`, not 301 digits).
pub fn written(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A percentage `p` (a fraction times 100) with `decimals` decimals and a `%`, signed if
/// asked; from 1e6 % up with an exponent (an error of 5e101 % printed 100 digits).
pub fn percent(p: f64, decimals: usize, signed: bool) -> String {
    match (p.abs() < 1e6 || !p.is_finite(), signed) {
        (true, true) => format!("{p:+.decimals$}%"),
        (true, false) => format!("{p:.decimals$}%"),
        (false, true) => format!("{p:+.decimals$e}%"),
        (false, false) => format!("{p:.decimals$e}%"),
    }
}

/// `x` with `digits` significant digits (at least 1): fixed notation from 1e-3 up to
/// 1e6, else an exponent; zero, infinities and NaN as Rust writes them.
pub fn sig(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.0$e}", digits - 1)
    }
}

/// `x` as written in a label (`ux(100,0)`): Rust's shortest form where it is short (at
/// most 12 characters), else six significant digits without trailing zeros, as C's `%g`
/// (`0.333333`, `3e-30`, `1.23457e20`; an exponent below 1e-3 as in [`sig`]).
pub fn short(x: f64) -> String {
    let plain = format!("{x}");
    if plain.len() <= 12 {
        return plain;
    }
    let trim = |m: &str| -> String {
        if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            m.to_string()
        }
    };
    if (1e-3..1e6).contains(&x.abs()) {
        trim(&sig(x, 6))
    } else {
        let e = format!("{x:.5e}");
        let (m, exp) = e.split_once('e').expect("an exponent");
        format!("{}e{exp}", trim(m))
    }
}

/// A point as `[x, y]`, each coordinate in [`short`] form.
pub fn point(p: [f64; 2]) -> String {
    format!("[{}, {}]", short(p[0]), short(p[1]))
}

#[cfg(test)]
mod tests {
    #[test]
    fn percentages_take_an_exponent_only_when_huge() {
        assert_eq!(percent(0.42, 2, true), "+0.42%");
        assert_eq!(percent(-2.9416, 3, false), "-2.942%");
        assert_eq!(percent(-4.9956e101, 2, true), "-5.00e101%");
        assert_eq!(percent(1e6, 3, false), "1.000e6%");
    }

    use super::*;

    #[test]
    fn significant_digits_in_fixed_or_exponent_notation() {
        assert_eq!(sig(0.8643, 4), "0.8643");
        assert_eq!(sig(28.4222, 4), "28.42");
        assert_eq!(sig(-183.33333333333334, 6), "-183.333");
        assert_eq!(sig(123456.0, 3), "123456");
        assert_eq!(sig(1e-3, 4), "0.001000");
        assert_eq!(sig(9.5e-4, 4), "9.500e-4");
        assert_eq!(sig(2.5e-9, 4), "2.500e-9");
        assert_eq!(sig(1e6, 4), "1.000e6");
        assert_eq!(sig(1.7e308, 2), "1.7e308");
        assert_eq!(sig(0.0, 4), "0");
        assert_eq!(sig(f64::NAN, 4), "NaN");
        assert_eq!(sig(f64::NEG_INFINITY, 4), "-inf");
        assert_eq!(sig(5.0, 0), "5");
        assert_eq!(point([175.0, 0.0]), "[175, 0]");
        assert_eq!(point([183.33333333333334, 1e-51]), "[183.333, 1e-51]");
        for (x, want) in [
            (100.0, "100"),
            (-30.5, "-30.5"),
            (1000000010.0, "1000000010"),
            (1.0 / 3.0, "0.333333"),
            (2.0 / 3.0e3, "6.66667e-4"),
            (3e-30, "3e-30"),
            (-1.5e-50, "-1.5e-50"),
            (1.23456789e20, "1.23457e20"),
            (123456.78912345, "123457"),
            (0.1 + 0.2, "0.3"),
        ] {
            assert_eq!(short(x), want, "{x:e}");
        }
    }
}
