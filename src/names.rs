//! Enums parsed from their names through one table each: a type lists its variants with
//! their names once, and parsing, messages and the command line's choices read that list.

/// An enum with a fixed set of named variants.
pub trait Named: Copy + PartialEq + 'static {
    /// Every variant with its name, in the order messages list them.
    const NAMES: &'static [(Self, &'static str)];

    /// The variant's name.
    fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(v, _)| *v == self)
            .map(|(_, n)| *n)
            .expect("every variant is in NAMES")
    }

    /// The variant called `name`.
    fn parse(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(v, _)| *v)
    }

    /// The names, comma-separated, for messages.
    fn choices() -> String {
        let names: Vec<&str> = Self::NAMES.iter().map(|(_, n)| *n).collect();
        names.join(", ")
    }

    /// Parses `value` for `key`, with a message naming the key and the choices.
    fn parse_for(key: &str, value: &str) -> Result<Self, String> {
        Self::parse(value)
            .ok_or_else(|| format!("{key}: '{value}' is not one of {}", Self::choices()))
    }
}

/// Implements `Display`, `serde::Serialize` and `serde::Deserialize` through the names,
/// so a scene file's strings become enums at the edge and go out as the same strings.
#[macro_export]
macro_rules! deserialize_named {
    ($t:ty) => {
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                <$t as $crate::names::Named>::parse(&s).ok_or_else(|| {
                    serde::de::Error::custom(format!(
                        "'{s}' is not one of {}",
                        <$t as $crate::names::Named>::choices()
                    ))
                })
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::names::Named::name(*self))
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str($crate::names::Named::name(*self))
            }
        }
    };
}

/// `n` and `word`, plural unless `n` is 1: `1 rank`, `2 ranks`.
pub fn count(n: usize, word: &str) -> String {
    if n == 1 {
        format!("{n} {word}")
    } else {
        format!("{n} {word}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_count_is_plural_unless_one() {
        assert_eq!(count(1, "rank"), "1 rank");
        assert_eq!(count(0, "rank"), "0 ranks");
        assert_eq!(count(3, "rank"), "3 ranks");
    }

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Colour {
        Red,
        Blue,
    }

    impl Named for Colour {
        const NAMES: &'static [(Self, &'static str)] =
            &[(Colour::Red, "red"), (Colour::Blue, "blue")];
    }

    #[test]
    fn names_round_trip_and_unknown_names_are_refused_with_the_choices() {
        for &(c, n) in Colour::NAMES {
            assert_eq!(c.name(), n);
            assert_eq!(Colour::parse(n), Some(c));
        }
        assert_eq!(Colour::parse("green"), None);
        assert_eq!(
            Colour::parse_for("--colour", "green").unwrap_err(),
            "--colour: 'green' is not one of red, blue"
        );
    }
}
