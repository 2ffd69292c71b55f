//! FNV-1a, a 64-bit hash of bytes: the fingerprints that tie a checkpoint to its run.

/// A running FNV-1a hash.
#[derive(Clone, Copy, Debug)]
pub struct Fnv(pub u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Adds `b`.
    pub fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// The hash so far, as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }

    /// The hash of `b`, as 16 hex digits.
    pub fn of(b: &[u8]) -> String {
        let mut h = Fnv::default();
        h.bytes(b);
        h.hex()
    }
}

#[cfg(test)]
mod tests {
    use super::Fnv;

    /// The published FNV-1a 64 test vectors.
    #[test]
    fn fnv1a_gives_the_published_hashes() {
        assert_eq!(Fnv::of(b""), "cbf29ce484222325");
        assert_eq!(Fnv::of(b"a"), "af63dc4c8601ec8c");
        assert_eq!(Fnv::of(b"foobar"), "85944171f73967e8");
    }
}
