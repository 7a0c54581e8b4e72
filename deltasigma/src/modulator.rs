//! The ΔΣ modulator in error-feedback form:
//!
//! y[n] = u[n] + ((H − 1)·e)[n],  q[n] = Q(y[n] + d[n]),  e[n] = q[n] − y[n],
//!
//! so q = u + H·e exactly (STF = 1, NTF = H). H − 1 = (b − a)/a is strictly proper, so its
//! output at n depends only on past errors and is available before quantizing. It is run in
//! transposed direct form II on a fixed-size state (no allocation per tick), with kernels
//! unrolled per order (≤ 16) and a binary-quantizer path without compare or branch on the
//! loop-carried chain. FIR NTFs (a == [1]) skip the stability check and need no pole terms
//! (b = c in the update), so they run the same kernel at the same cost. d is optional Gaussian
//! dither; it is part of e, so it is shaped by H like the quantization error rather than
//! added to the output.

use crate::gauss::Gauss;
use crate::tf;

/// Largest NTF order the fixed-size state holds.
pub const MAX_ORDER: usize = 64;

/// DELSIG's `ds_quantize` for `levels` levels {−(L−1), −(L−3), …, L−1}: nearest level, ties
/// rounded up, clipped to ±(L−1). For L = 2: +1 if y ≥ 0 else −1.
#[inline(always)]
pub fn quantize(y: f64, levels: u32) -> f64 {
    if levels == 2 {
        return if y >= 0.0 { 1.0 } else { -1.0 };
    }
    let lm1 = (levels - 1) as f64;
    // Clamping first keeps the integer conversion in range; the final clip is DELSIG's.
    let yc = y.clamp(-lm1 - 2.0, lm1 + 2.0);
    let q = if levels.is_multiple_of(2) {
        2.0 * fast_floor(0.5 * yc) + 1.0
    } else {
        2.0 * fast_floor(0.5 * (yc + 1.0))
    };
    q.clamp(-lm1, lm1)
}

/// floor() for |x| < 2⁶³ without a libm call (baseline x86-64 has no SSE4.1 `roundsd`).
#[inline(always)]
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// Error-feedback ΔΣ modulator with NTF H = b/a (see the module doc).
#[derive(Clone, Debug)]
pub struct Modulator {
    /// Order of H − 1 (length of the state).
    n: usize,
    fir: bool,
    /// c[i] = b[i+1] − a[i+1], the numerator of H − 1 without its zero leading term.
    c: [f64; MAX_ORDER],
    /// b[i+1]: with e = q − u − w the update s ← s' + c·e − a·w becomes
    /// (s' − c·u) − b·w + c·q, which keeps the error subtraction off the loop-carried chain.
    bw: [f64; MAX_ORDER],
    /// Transposed-DF-II state; s[n] stays 0 so the update needs no special last step.
    s: [f64; MAX_ORDER + 1],
    levels: u32,
    dither: f64,
    seed: i32,
    gauss: Gauss,
    /// The last MAX_ORDER errors e (ring, newest at `pos − 1`): the error memory that a new
    /// FIR NTF continues from ([`Modulator::retarget`]). Off the loop-carried chain.
    errors: [f64; MAX_ORDER],
    pos: usize,
}

impl Modulator {
    /// Modulator for NTF H = b/a (ascending powers of z⁻¹), `levels` quantizer levels,
    /// Gaussian dither of RMS `dither` (0 = none) on the normalized quantizer input, PRNG seed
    /// `seed`.
    ///
    /// b and a are normalized by a[0]; b[0] must then be 1 (H(∞) = 1, needed for the loop to
    /// be causal). The denominator must be stable. Errors name the FMU parameter concerned.
    pub fn new(b: &[f64], a: &[f64], levels: u32, dither: f64, seed: i32) -> Result<Self, String> {
        if levels < 2 {
            return Err(format!("quantizer_levels: must be >= 2, got {levels}"));
        }
        if !dither.is_finite() || dither < 0.0 {
            return Err(format!(
                "dither: must be a finite number >= 0, got {dither}"
            ));
        }
        if b.is_empty() || a.is_empty() {
            return Err("ntf: b and a must be non-empty".into());
        }
        if b.iter().chain(a).any(|v| !v.is_finite()) {
            return Err("ntf: coefficients must be finite".into());
        }
        let a0 = a[0];
        if a0 == 0.0 {
            return Err("ntf: a[0] must be nonzero".into());
        }
        let mut bn: Vec<f64> = b.iter().map(|v| v / a0).collect();
        let mut an: Vec<f64> = a.iter().map(|v| v / a0).collect();
        if (bn[0] - 1.0).abs() > 1e-9 {
            return Err(format!(
                "ntf: b[0] must equal a[0] (NTF(inf) = 1, error-feedback realizable), got b[0]/a[0] = {}",
                bn[0]
            ));
        }
        bn[0] = 1.0;
        an[0] = 1.0;
        let (bn, an) = (tf::trim_trailing_zeros(&bn), tf::trim_trailing_zeros(&an));
        let n = bn.len().max(an.len()) - 1;
        if n > MAX_ORDER {
            return Err(format!("ntf: order {n} exceeds the maximum {MAX_ORDER}"));
        }
        let fir = an.len() == 1;
        if !fir {
            let pmax = tf::roots(an)
                .iter()
                .map(|p| p.norm())
                .fold(0.0f64, f64::max);
            if pmax >= 1.0 || pmax.is_nan() {
                return Err(format!(
                    "ntf: unstable denominator, largest pole magnitude {pmax}"
                ));
            }
        }
        let mut c = [0.0; MAX_ORDER];
        let mut bw = [0.0; MAX_ORDER];
        for i in 0..n {
            let bi = bn.get(i + 1).copied().unwrap_or(0.0);
            let ai = an.get(i + 1).copied().unwrap_or(0.0);
            c[i] = bi - ai;
            bw[i] = bi;
        }
        Ok(Modulator {
            n,
            fir,
            c,
            bw,
            s: [0.0; MAX_ORDER + 1],
            levels,
            dither,
            seed,
            gauss: Gauss::new(seed),
            errors: [0.0; MAX_ORDER],
            pos: 0,
        })
    }

    /// One clock tick with normalized input u: returns (q, y), q the output level and y the
    /// loop-filter output u + ((H − 1)·e)[n] (without dither; with dither 0, q = Q(y)).
    ///
    /// Orders up to 16 run a kernel specialized (unrolled) for their order, selected by a
    /// well-predicted jump. The caller keeps u finite: a NaN would propagate into the state.
    #[inline]
    pub fn tick(&mut self, u: f64) -> (f64, f64) {
        macro_rules! dispatch {
            ($($k:literal)*) => {
                match self.n {
                    $($k => self.step_order::<$k>(u),)*
                    _ => self.step_any_order(u),
                }
            };
        }
        dispatch!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    }

    #[inline(never)]
    fn dither_sample(&mut self) -> f64 {
        self.dither * self.gauss.next()
    }

    /// One tick of an NTF of order N (the kernel [`Modulator::tick`] selects).
    #[inline(always)]
    fn step_order<const N: usize>(&mut self, u: f64) -> (f64, f64) {
        self.with_kernel::<N, false, false, _>(|k| k.tick(u))
    }

    /// Runs `f` on the order-N kernel: the filter state and coefficients copied into locals
    /// (registers, not memory: the state read at a tick is the one written at the tick before,
    /// and a store-to-load round trip would sit on that chain), written back afterwards.
    /// FIR = true is for FIR NTFs only (b = c: half the coefficients to hold), BINARY = true
    /// for two levels without dither only (no branch on either in the loop).
    #[inline(always)]
    pub(crate) fn with_kernel<const N: usize, const FIR: bool, const BINARY: bool, R>(
        &mut self,
        f: impl FnOnce(&mut Kernel<'_, N, FIR, BINARY>) -> R,
    ) -> R {
        debug_assert!(!FIR || self.fir);
        debug_assert!(!BINARY || self.is_binary_undithered());
        let mut k = Kernel {
            s: std::array::from_fn(|i| self.s[i]),
            c: std::array::from_fn(|i| self.c[i]),
            bw: std::array::from_fn(|i| self.bw[i]),
            levels: self.levels,
            dither: self.dither,
            gauss: &mut self.gauss,
            errors: &mut self.errors,
            pos: self.pos,
        };
        let r = f(&mut k);
        let (s, pos) = (k.s, k.pos);
        self.s[..N].copy_from_slice(&s);
        self.pos = pos;
        r
    }

    /// One tick of an NTF of any order (the kernel beyond the unrolled ones).
    pub(crate) fn step_any_order(&mut self, u: f64) -> (f64, f64) {
        let n = self.n;
        let u = u + 0.0;
        let w = self.s[0];
        let y = u + w;
        let yq = if self.dither > 0.0 {
            y + self.dither_sample()
        } else {
            y
        };
        let q = quantize(yq, self.levels);
        let s = &mut self.s[..=n];
        let (c, bw) = (&self.c[..n], &self.bw[..n]);
        for i in 0..n {
            s[i] = ((s[i + 1] - c[i] * u) - bw[i] * w) + c[i] * q;
        }
        self.remember(q - y);
        (q, y)
    }

    #[inline(always)]
    fn remember(&mut self, e: f64) {
        self.errors[self.pos % MAX_ORDER] = e;
        self.pos = self.pos.wrapping_add(1);
    }

    /// The error k ≥ 1 ticks back, e[n − k] (0 before the start).
    fn error_back(&self, k: usize) -> f64 {
        if k > self.pos.min(MAX_ORDER) {
            return 0.0;
        }
        self.errors[(self.pos - k) % MAX_ORDER]
    }

    /// Switches to the FIR NTF b (b[0] = 1) without losing the error memory: the filter state
    /// becomes what the new H − 1 makes of the last errors, as if it had always been in force
    /// (w[n] = Σ_{k≥1} b_k e[n − k]). The dither stream continues. Only FIR NTFs: an IIR state
    /// also holds past outputs of its poles, which no past error determines alone.
    pub fn retarget(&mut self, b: &[f64]) -> Result<(), String> {
        let next = Modulator::new(b, &[1.0], self.levels, self.dither, self.seed)?;
        if !self.fir {
            return Err("ntf: only an FIR NTF can be replaced during a run".into());
        }
        let n = next.n;
        let mut s = [0.0; MAX_ORDER + 1];
        // Transposed form: s_i = Σ_{k=i}^{n−1} c_k e[n − 1 − (k − i)] (c = b₁…b_n for FIR).
        for (i, si) in s.iter_mut().enumerate().take(n) {
            *si = (i..n).map(|k| next.c[k] * self.error_back(k - i + 1)).sum();
        }
        self.n = n;
        self.c = next.c;
        self.bw = next.bw;
        self.s = s;
        Ok(())
    }

    /// Back to the state right after construction (zero filter state, PRNG reseeded).
    pub fn reset(&mut self) {
        self.s = [0.0; MAX_ORDER + 1];
        self.errors = [0.0; MAX_ORDER];
        self.pos = 0;
        self.gauss = Gauss::new(self.seed);
    }

    /// Whether the quantizer is binary and runs without dither (the commonest loop).
    pub fn is_binary_undithered(&self) -> bool {
        self.levels == 2 && self.dither == 0.0
    }

    /// Order of the NTF as realized (length of the filter state).
    pub fn order(&self) -> usize {
        self.n
    }

    /// Whether the NTF is FIR (a == [1]): no pole terms (b = c in the update), no stability
    /// check needed.
    pub fn is_fir(&self) -> bool {
        self.fir
    }

    /// Length of `state()`: the filter state, then the 4 PRNG words as 8 32-bit halves, then
    /// the Box–Muller spare flag and value, then the error memory (MAX_ORDER errors, newest
    /// last) and the number of ticks it has seen (capped at MAX_ORDER).
    pub fn state_len(&self) -> usize {
        self.n + 10 + MAX_ORDER + 1
    }

    /// Complete dynamic state. The u64 PRNG words are split into 32-bit halves, each exactly
    /// representable as a finite f64, so the state survives any f64 round trip (text, JSON,
    /// NaN-canonicalizing copies), unlike raw `f64::from_bits` patterns.
    pub fn state(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.state_len());
        v.extend_from_slice(&self.s[..self.n]);
        self.gauss.save(&mut v);
        v.extend((1..=MAX_ORDER).rev().map(|k| self.error_back(k)));
        v.push(self.pos.min(MAX_ORDER) as f64);
        v
    }

    /// Restores a `state()` taken from a modulator with the same NTF; validated first, left
    /// unchanged on error.
    pub fn set_state(&mut self, st: &[f64]) -> Result<(), String> {
        if st.len() != self.state_len() {
            return Err(format!(
                "state: expected {} values, got {}",
                self.state_len(),
                st.len()
            ));
        }
        let (filt, rest) = st.split_at(self.n);
        if filt.iter().any(|v| !v.is_finite()) {
            return Err("state: non-finite filter state".into());
        }
        let gauss = Gauss::load(&rest[..Gauss::STATE_LEN])?;
        let (errors, seen) = (&rest[10..10 + MAX_ORDER], rest[10 + MAX_ORDER]);
        if errors.iter().any(|v| !v.is_finite())
            || !(0.0..=MAX_ORDER as f64).contains(&seen)
            || seen.fract() != 0.0
        {
            return Err("state: corrupt error memory".into());
        }
        self.s[..self.n].copy_from_slice(filt);
        self.s[self.n..].fill(0.0);
        self.gauss = gauss;
        // Newest last: ring position `seen` (mod MAX_ORDER) follows the newest.
        self.pos = seen as usize;
        for (k, &e) in errors.iter().rev().enumerate() {
            let back = k + 1;
            self.errors[(self.pos + MAX_ORDER - back) % MAX_ORDER] = e;
        }
        Ok(())
    }
}

/// The order-N error-feedback loop on local copies of a [`Modulator`]'s state
/// ([`Modulator::with_kernel`]).
pub(crate) struct Kernel<'a, const N: usize, const FIR: bool, const BINARY: bool> {
    s: [f64; N],
    c: [f64; N],
    bw: [f64; N],
    levels: u32,
    dither: f64,
    gauss: &'a mut Gauss,
    errors: &'a mut [f64; MAX_ORDER],
    pos: usize,
}

impl<const N: usize, const FIR: bool, const BINARY: bool> Kernel<'_, N, FIR, BINARY> {
    /// One tick: (q, y) as [`Modulator::tick`].
    #[inline(always)]
    pub(crate) fn tick(&mut self, u: f64) -> (f64, f64) {
        // u + 0.0 turns −0 into +0 (off the critical path), so y is never −0 and its sign bit
        // is exactly DELSIG's test y >= 0.
        let u = u + 0.0;
        let w = if N > 0 { self.s[0] } else { 0.0 };
        let y = u + w;
        let yq = if !BINARY && self.dither > 0.0 {
            y + self.dither_sample()
        } else {
            y
        };
        // s[N] is 0: the last state takes no successor.
        let next = |s: &[f64; N], i: usize| if i + 1 < N { s[i + 1] } else { 0.0 };
        // For an FIR NTF b = c exactly (c = b − 0).
        let b = |k: &Self, i: usize| if FIR { k.c[i] } else { k.bw[i] };
        let q = if BINARY || self.levels == 2 {
            // Binary: q = copysign(1, y) (bit operations, no compare or branch on the
            // tick-to-tick chain: the bitstream is noise, a branch would mispredict half the
            // time); update t + c·q, t = (s' − c·u) − b·w with the u terms first so that only
            // the ·w product and c·q are on the chain. (c·q as c with y's sign bit flipped in
            // is exact too, but compilers move that bit through an integer register: slower.)
            let q = 1f64.copysign(yq);
            for i in 0..N {
                let t = (next(&self.s, i) - self.c[i] * u) - b(self, i) * w;
                self.s[i] = t + self.c[i] * q;
            }
            q
        } else {
            let q = quantize(yq, self.levels);
            for i in 0..N {
                self.s[i] = ((next(&self.s, i) - self.c[i] * u) - b(self, i) * w) + self.c[i] * q;
            }
            q
        };
        self.errors[self.pos % MAX_ORDER] = q - y;
        self.pos = self.pos.wrapping_add(1);
        (q, y)
    }

    #[inline(never)]
    fn dither_sample(&mut self) -> f64 {
        self.dither * self.gauss.next()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delsig::synthesize_ntf;

    const N: usize = 100_000;

    fn delsig4() -> (Vec<f64>, Vec<f64>) {
        synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap().to_ba()
    }

    /// 9-tap FIR NTF: the order-4 DELSIG NTF's impulse response truncated (h[0] = 1).
    fn fir8() -> Vec<f64> {
        // The first 9 impulse-response samples of the DELSIG NTF, used as an FIR NTF.
        let (b, a) = delsig4();
        let mut impulse = vec![0.0; 9];
        impulse[0] = 1.0;
        filter(&b, &a, &impulse)
    }

    fn input(k: usize, amp: f64) -> f64 {
        amp * (2.0 * std::f64::consts::PI * 50.0 * k as f64 / 100_000.0).sin()
    }

    /// Direct-form-I filtering of x by b/a, independent of the modulator's realization.
    fn filter(b: &[f64], a: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for k in 0..x.len() {
            let mut acc = 0.0;
            for (i, bi) in b.iter().enumerate() {
                if k >= i {
                    acc += bi * x[k - i];
                }
            }
            for (i, ai) in a.iter().enumerate().skip(1) {
                if k >= i {
                    acc -= ai * y[k - i];
                }
            }
            y[k] = acc;
        }
        y
    }

    fn check_loop(b: &[f64], a: &[f64], levels: u32, amp: f64) {
        let mut m = Modulator::new(b, a, levels, 0.0, 1).unwrap();
        let (mut u, mut v, mut e) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
        let mut ymax = 0.0f64;
        for k in 0..N {
            u[k] = input(k, amp);
            let (q, y) = m.tick(u[k]);
            assert_eq!(q, quantize(y, levels), "tick {k}");
            v[k] = q;
            e[k] = q - y;
            ymax = ymax.max(y.abs());
        }
        assert!(
            ymax < 10.0 * levels as f64,
            "loop looks unstable: max |y| = {ymax}"
        );
        let he = filter(b, a, &e);
        let worst = (0..N)
            .map(|k| (v[k] - (u[k] + he[k])).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "v − (u + H·e) up to {worst:e}");
    }

    #[test]
    fn iir_loop_identity_and_quantizer_binary() {
        let (b, a) = delsig4();
        check_loop(&b, &a, 2, 190.0 / 320.0);
    }

    #[test]
    fn iir_loop_identity_multilevel() {
        let (b, a) = delsig4();
        check_loop(&b, &a, 5, 0.6 * 4.0);
        check_loop(&b, &a, 8, 0.6 * 7.0);
    }

    #[test]
    fn fir_loop_identity() {
        let h = fir8();
        let m = Modulator::new(&h, &[1.0], 2, 0.0, 1).unwrap();
        assert!(m.is_fir() && m.order() == 8);
        check_loop(&h, &[1.0], 2, 0.5);
        check_loop(&h, &[1.0], 3, 0.5 * 2.0);
    }

    #[test]
    fn orders_above_the_unrolled_kernels() {
        // H = (1 + 0.3 z⁻¹⁷)/(1 − 0.2 z⁻¹⁸): order 18, runs the generic loop; ‖H − 1‖₁ ≈ 0.6.
        let mut b = vec![0.0; 18];
        b[0] = 1.0;
        b[17] = 0.3;
        let mut a = vec![0.0; 19];
        a[0] = 1.0;
        a[18] = -0.2;
        assert_eq!(Modulator::new(&b, &a, 2, 0.0, 1).unwrap().order(), 18);
        check_loop(&b, &a, 2, 0.3);
        check_loop(&b, &a, 4, 0.3 * 3.0);
        check_loop(&b, &[1.0], 2, 0.3);
    }

    #[test]
    fn the_generic_loop_is_the_unrolled_kernels_bit_for_bit() {
        // The loop orders above 16 run, on an order the kernels cover: the same ticks, dither
        // included (the same Gaussian draws, scaled alike), for binary and multilevel quantizers.
        let (b, a) = delsig4();
        for (levels, dither, amp) in [(2, 0.0, 0.5), (2, 0.1, 0.5), (5, 0.3, 0.6 * 4.0)] {
            let mut unrolled = Modulator::new(&b, &a, levels, dither, 11).unwrap();
            let mut generic = unrolled.clone();
            for k in 0..N {
                let u = input(k, amp);
                assert_eq!(
                    unrolled.tick(u),
                    generic.step_any_order(u),
                    "L={levels} d={dither} tick {k}"
                );
            }
            // The same state too: the filter and the error memory a retarget continues from.
            assert_eq!(unrolled.state(), generic.state());
        }
    }

    #[test]
    fn fir_detected_with_zero_padded_denominator() {
        let h = fir8();
        let mut m1 = Modulator::new(&h, &[1.0], 2, 0.0, 1).unwrap();
        let mut m2 = Modulator::new(&h, &[2.0, 0.0, 0.0].map(|v| v / 2.0), 2, 0.0, 1).unwrap();
        assert!(m2.is_fir());
        for k in 0..1000 {
            assert_eq!(m1.tick(input(k, 0.5)), m2.tick(input(k, 0.5)));
        }
    }

    #[test]
    fn quantizer_levels_match_ds_quantize() {
        for levels in 2..=9u32 {
            let lm1 = (levels - 1) as f64;
            let set: Vec<f64> = (0..levels).map(|i| -lm1 + 2.0 * i as f64).collect();
            for i in -4000..=4000 {
                let y = i as f64 * (levels as f64 + 1.0) / 2000.0 + 1e-7;
                let q = quantize(y, levels);
                assert!(set.contains(&q), "L={levels} y={y} q={q}");
                // Nearest level (never more than 1 away inside the range).
                let best = set
                    .iter()
                    .map(|l| (l - y).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    ((q - y).abs() - best).abs() < 1e-12,
                    "L={levels} y={y} q={q}"
                );
            }
            // Ties go up (DELSIG's floor form) and the range clips.
            assert_eq!(quantize(1e9, levels), lm1);
            assert_eq!(quantize(-1e9, levels), -lm1);
        }
        assert_eq!(quantize(0.0, 2), 1.0);
        assert_eq!(quantize(-1e-300, 2), -1.0);
        assert_eq!(quantize(0.0, 4), 1.0); // tie between −1 and 1
        assert_eq!(quantize(1.0, 3), 2.0); // tie between 0 and 2
        assert_eq!(quantize(-1.0, 3), 0.0);
        assert_eq!(quantize(0.999, 3), 0.0);
    }

    #[test]
    fn dither_is_reproducible_and_gaussian() {
        let (b, a) = delsig4();
        let run = |seed| {
            let mut m = Modulator::new(&b, &a, 2, 0.1, seed).unwrap();
            (0..N).map(|k| m.tick(input(k, 0.5)).0).collect::<Vec<_>>()
        };
        let r1 = run(7);
        assert_eq!(r1, run(7));
        assert_ne!(r1, run(8));
        let mut g = Gauss::new(1);
        let xs: Vec<f64> = (0..N).map(|_| g.next()).collect();
        let mean = xs.iter().sum::<f64>() / N as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / N as f64;
        assert!(
            mean.abs() < 0.02 && (var - 1.0).abs() < 0.02,
            "mean {mean} var {var}"
        );
        // Dither changes the bitstream but not the identity q = u + H·e.
        let mut m = Modulator::new(&b, &a, 2, 0.05, 3).unwrap();
        let (mut u, mut v, mut e) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
        for k in 0..N {
            u[k] = input(k, 0.5);
            let (q, y) = m.tick(u[k]);
            v[k] = q;
            e[k] = q - y;
        }
        let he = filter(&b, &a, &e);
        let worst = (0..N)
            .map(|k| (v[k] - u[k] - he[k]).abs())
            .fold(0.0, f64::max);
        let emax = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(emax < 10.0, "dithered loop unstable: max |e| = {emax}");
        assert!(worst < 1e-9, "dithered: v − (u + H·e) up to {worst:e}");
    }

    #[test]
    fn save_restore_continues_bit_identically() {
        let (b, a) = delsig4();
        for (bb, aa, dither) in [
            (b.clone(), a.clone(), 0.2),
            (fir8(), vec![1.0], 0.0),
            (b, a, 0.0),
        ] {
            let mut m = Modulator::new(&bb, &aa, 2, dither, 42).unwrap();
            // An odd number of dithered ticks leaves a Box–Muller spare cached.
            for k in 0..50_001 {
                m.tick(input(k, 0.5));
            }
            let st = m.state();
            assert_eq!(st.len(), m.state_len());
            assert!(st.iter().all(|v| v.is_finite()));
            let cont: Vec<(f64, f64)> = (50_001..N).map(|k| m.tick(input(k, 0.5))).collect();
            let mut m2 = Modulator::new(&bb, &aa, 2, dither, 1).unwrap();
            m2.set_state(&st).unwrap();
            let again: Vec<(f64, f64)> = (50_001..N).map(|k| m2.tick(input(k, 0.5))).collect();
            assert!(cont
                .iter()
                .zip(&again)
                .all(|(x, y)| x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits()));
            // Reset reproduces a fresh instance.
            m.reset();
            let mut fresh = Modulator::new(&bb, &aa, 2, dither, 42).unwrap();
            for k in 0..100 {
                assert_eq!(m.tick(input(k, 0.5)), fresh.tick(input(k, 0.5)));
            }
        }
    }

    /// After `retarget` the loop runs as if the new NTF had always been in force on the same
    /// error history: y[n] = u[n] + Σ_{k≥1} h2_k e[n − k], with e from before the switch too.
    #[test]
    fn retarget_keeps_the_error_memory() {
        let h1 = fir8();
        let mut h2 = h1.clone();
        h2[3] += 0.05;
        h2[8] -= 0.02;
        // Early (3 errors, fewer than the new order needs: those before the start are 0) and
        // late (the memory full).
        for switch in [3, N] {
            let mut m = Modulator::new(&h1, &[1.0], 2, 0.0, 1).unwrap();
            let (mut e, mut worst) = (Vec::new(), 0.0f64);
            for k in 0..2 * N {
                if k == switch {
                    m.retarget(&h2).unwrap();
                    // The state survives a save/restore across the switch.
                    let mut copy = Modulator::new(&h2, &[1.0], 2, 0.0, 9).unwrap();
                    copy.set_state(&m.state()).unwrap();
                    assert_eq!(copy.state(), m.state());
                }
                let u = input(k, 0.5);
                let (q, y) = m.tick(u);
                let h = if k < switch { &h1 } else { &h2 };
                let fb: f64 = (1..h.len())
                    .filter(|&j| j <= k)
                    .map(|j| h[j] * e[k - j])
                    .sum();
                worst = worst.max((y - (u + fb)).abs());
                e.push(q - y);
            }
            assert!(
                worst < 1e-9,
                "switch at {switch}: y − (u + (H − 1)e) up to {worst:e}"
            );
        }
        let (b, a) = delsig4();
        let mut iir = Modulator::new(&b, &a, 2, 0.0, 1).unwrap();
        assert!(iir.retarget(&h1).unwrap_err().contains("FIR"));
    }

    #[test]
    fn set_state_rejects_bad_input_and_keeps_state() {
        let (b, a) = delsig4();
        let mut m = Modulator::new(&b, &a, 2, 0.1, 1).unwrap();
        m.tick(0.3);
        let st = m.state();
        assert!(m.set_state(&st[1..]).is_err());
        let mut bad = st.clone();
        bad[0] = f64::NAN;
        assert!(m.set_state(&bad).is_err());
        let mut bad = st.clone();
        bad[m.order()] = 0.5;
        assert!(m.set_state(&bad).is_err());
        let mut bad = st.clone();
        bad[m.order() + 8] = 2.0;
        assert!(m.set_state(&bad).is_err());
        // The error memory: each of a non-finite error and a tick count outside 0..=MAX_ORDER
        // or not whole refused alone.
        let seen = st.len() - 1;
        for (i, v) in [
            (seen - 1, f64::INFINITY),
            (seen, -1.0),
            (seen, 65.0),
            (seen, 0.5),
        ] {
            let mut bad = st.clone();
            bad[i] = v;
            assert_eq!(
                m.set_state(&bad).unwrap_err(),
                "state: corrupt error memory",
                "[{i}] = {v}"
            );
        }
        assert_eq!(m.state(), st);
        // A state one tick in (the error memory's ring not yet wrapped) restores as it was.
        let mut fresh = Modulator::new(&b, &a, 2, 0.1, 5).unwrap();
        fresh.set_state(&st).unwrap();
        assert_eq!(fresh.state(), st);
    }

    #[test]
    fn constructor_errors_name_parameters() {
        let (b, a) = delsig4();
        assert!(Modulator::new(&b, &a, 1, 0.0, 1)
            .unwrap_err()
            .starts_with("quantizer_levels"));
        assert!(Modulator::new(&b, &a, 2, -1.0, 1)
            .unwrap_err()
            .starts_with("dither"));
        assert!(Modulator::new(&b, &a, 2, f64::NAN, 1)
            .unwrap_err()
            .starts_with("dither"));
        assert!(Modulator::new(&[0.5, 1.0], &[1.0], 2, 0.0, 1)
            .unwrap_err()
            .starts_with("ntf"));
        assert!(Modulator::new(&[1.0, -1.0], &[1.0, -1.5], 2, 0.0, 1)
            .unwrap_err()
            .contains("unstable"));
        assert!(Modulator::new(&[1.0, f64::INFINITY], &[1.0], 2, 0.0, 1).is_err());
        assert!(Modulator::new(&vec![1.0; 70], &[1.0], 2, 0.0, 1).is_err());
        // Scaled coefficients are normalized by a[0].
        let b2: Vec<f64> = b.iter().map(|v| 2.0 * v).collect();
        let a2: Vec<f64> = a.iter().map(|v| 2.0 * v).collect();
        assert!(Modulator::new(&b2, &a2, 2, 0.0, 1).is_ok());
        // H = 1: no shaping, plain quantizer.
        let mut m = Modulator::new(&[1.0], &[1.0], 3, 0.0, 1).unwrap();
        assert_eq!(m.tick(0.7), (0.0, 0.7));
    }

    /// Timing: `cargo test --release --lib -- --ignored --nocapture bench_tick`. Prints
    /// wall-clock and thread-CPU-time figures (the machine is shared; CPU time from /proc has
    /// 10 ms resolution, hence the long runs); each case must stay stable and run faster than
    /// pydsm's C simulateDSM (the paper's authors' toolbox, measured on this machine).
    #[test]
    #[ignore]
    fn bench_tick() {
        use std::hint::black_box;
        fn cpu_seconds() -> f64 {
            let st = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
            let rest = st.rsplit(')').next().unwrap_or("");
            // Fields after the command name: state, ppid, …; utime and stime are the 12th
            // and 13th, in clock ticks of 10 ms.
            let f: Vec<&str> = rest.split_whitespace().collect();
            let tick = |i: usize| {
                f.get(i)
                    .and_then(|x| x.parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            };
            (tick(11) + tick(12)) / 100.0
        }
        let (b, a) = delsig4();
        // (name, b, a, levels, dither, ns/tick of pydsm's C simulateDSM: the bound)
        let cases = [
            ("order-4 IIR, L=2", b.clone(), a.clone(), 2u32, 0.0, 242.0),
            ("order-8 FIR, L=2", fir8(), vec![1.0], 2, 0.0, 205.0),
            ("order-4 IIR, L=5", b.clone(), a.clone(), 5, 0.0, 242.0),
            ("order-4 IIR, L=2, dither 0.01", b, a, 2, 0.01, 242.0),
        ];
        // The paper's input, one period of 190 V at 50 Hz on a 320 V binary leg (0.59 peak),
        // tabulated so that the sine is not timed. (A DC input of 0.59 overloads the order-4
        // loop: without the FMU's reset its state diverges.)
        let period: Vec<f64> = (0..2000).map(|k| input(k, 0.59375)).collect();
        for (name, b, a, levels, dither, bound_ns) in cases {
            let mut m = Modulator::new(&b, &a, levels, dither, 1).unwrap();
            let ticks = 100_000_000usize;
            let (t0, c0) = (std::time::Instant::now(), cpu_seconds());
            let (mut acc, mut acc_u, mut y_max) = (0.0, 0.0, 0.0f64);
            for k in 0..ticks {
                let u = black_box(period[k % period.len()]);
                let (q, y) = m.tick(u);
                acc += q;
                acc_u += u;
                y_max = y_max.max(y.abs());
            }
            let wall = t0.elapsed().as_secs_f64() * 1e9 / ticks as f64;
            let cpu = (cpu_seconds() - c0) * 1e9 / ticks as f64;
            let dc_error = (acc - acc_u) / ticks as f64;
            eprintln!(
                "{name}: {wall:.2} ns/tick wall, {cpu:.2} ns/tick CPU, max|y| {y_max:.3}, mean(q) − mean(u) {dc_error:+.1e}"
            );
            // The loop stayed stable throughout: a bounded quantizer input, and (STF = 1) the
            // bitstream's mean is the input's up to NTF(1)·mean(e).
            assert!(
                y_max <= 2.0 * (levels - 1) as f64 + 2.0,
                "{name}: max|y| = {y_max}"
            );
            assert!(
                dc_error.abs() <= 1e-5,
                "{name}: mean(q) − mean(u) = {dc_error:e}"
            );
            assert!(
                wall < bound_ns,
                "{name}: {wall:.1} ns/tick, slower than simulateDSM's {bound_ns} ns"
            );
        }
    }
}
