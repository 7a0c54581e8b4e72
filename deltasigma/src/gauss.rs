//! The dither's Gaussian numbers: xoshiro256** seeded through splitmix64 and Box–Muller, with
//! a state that survives any f64 round trip (saved in FMU states).

/// xoshiro256** (Blackman & Vigna), seeded through splitmix64: small, fast, reproducible
/// across platforms, and its 256-bit state is easy to save exactly.
#[derive(Clone, Debug, PartialEq)]
struct Rng {
    s: [u64; 4],
}

impl Rng {
    fn from_seed(seed: i32) -> Self {
        let mut x = seed as i64 as u64;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
        }
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
}

/// Standard normal pairs by Box–Muller (fixed cost per pair, unlike the polar method's
/// rejection loop); the second value of each pair is cached.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Gauss {
    rng: Rng,
    spare: Option<f64>,
}

impl Gauss {
    /// Values in a saved state ([`Gauss::save`]).
    pub(crate) const STATE_LEN: usize = 10;

    /// The generator for `seed`, as at the start.
    pub(crate) fn new(seed: i32) -> Gauss {
        Gauss {
            rng: Rng::from_seed(seed),
            spare: None,
        }
    }

    /// Appends the state: the 4 PRNG words as 8 32-bit halves (each exactly a finite f64, so
    /// the state survives text, JSON and NaN-canonicalizing copies, unlike raw bit patterns),
    /// then the Box–Muller spare's flag and value.
    pub(crate) fn save(&self, v: &mut Vec<f64>) {
        for &w in &self.rng.s {
            v.push((w >> 32) as f64);
            v.push((w & 0xFFFF_FFFF) as f64);
        }
        match self.spare {
            Some(z) => v.extend_from_slice(&[1.0, z]),
            None => v.extend_from_slice(&[0.0, 0.0]),
        }
    }

    /// The generator of a [`Gauss::save`]d state (`STATE_LEN` values), validated.
    pub(crate) fn load(st: &[f64]) -> Result<Gauss, String> {
        if st.len() != Self::STATE_LEN {
            return Err(format!(
                "state: expected {} PRNG values, got {}",
                Self::STATE_LEN,
                st.len()
            ));
        }
        let mut words = [0u64; 4];
        for (k, w) in words.iter_mut().enumerate() {
            let (hi, lo) = (st[2 * k], st[2 * k + 1]);
            let ok = |h: f64| (0.0..4294967296.0).contains(&h) && h.fract() == 0.0;
            if !ok(hi) || !ok(lo) {
                return Err("state: corrupt PRNG words".into());
            }
            *w = ((hi as u64) << 32) | lo as u64;
        }
        if words == [0; 4] {
            return Err("state: PRNG state must not be all zero".into());
        }
        let spare = match (st[8], st[9]) {
            (0.0, _) => None,
            (f, z) if f == 1.0 && z.is_finite() => Some(z),
            _ => return Err("state: corrupt dither spare".into()),
        };
        Ok(Gauss {
            rng: Rng { s: words },
            spare,
        })
    }

    pub(crate) fn next(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        // u1 in (0, 1] so ln(u1) is finite; u2 in [0, 1).
        let u1 = ((self.rng.next_u64() >> 11) + 1) as f64 * SCALE;
        let u2 = (self.rng.next_u64() >> 11) as f64 * SCALE;
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}
