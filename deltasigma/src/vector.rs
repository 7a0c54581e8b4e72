//! The three-phase vector ΔΣ modulator: a two-level inverter's three legs as one quantizer
//! with 8 switching states (6 active vectors, two zero vectors) in the αβ plane, in place of
//! three independent binary quantizers. Quantities are in units of the rail v_full_scale.
//!
//! Clarke transform (amplitude-invariant) x = (2/3)(x_a + a·x_b + a²·x_c), a = e^{j2π/3}; state
//! s (bit k = leg k high, k = 0, 1, 2 for a, b, c) gives V_s = the transform of the legs ±1:
//! six active vectors of length 4/3 at multiples of 60° and V = 0 for 000 and 111. The loop is
//! error feedback with the real NTF H = b/a applied to the complex error,
//!
//! r[n] = Σ_{k≥1} (b_k − a_k)·e[n−k] − Σ_{k≥1} a_k·r[n−k],  y = u + r,  e = V_s − y,
//!
//! so V = U + H·E; the quantizer picks s minimizing |y − V_s|² + λ·|V_active|²·T(s_prev, s)
//! (T = legs that change), the zero vector as the zero state with fewer transitions. With
//! look-ahead D it picks the first state of the best sequence of D + 1 on the loop's predicted
//! y (the reference held), the costs summed. Order 1 with H = 1 − z⁻¹ is the hexagon
//! integrator x ← x + u − V (Luckjiff and Dobson).

use crate::gauss::Gauss;
use crate::tf::C64;

/// Largest NTF order the loop's fixed-size histories hold.
pub const MAX_VECTOR_ORDER: usize = 16;

/// Largest look-ahead: 7^(D+1) sequences bound the search (branch and bound prunes most).
pub const MAX_LOOKAHEAD: usize = 4;

/// |V| of an active vector, in units of the rail.
pub const ACTIVE_LENGTH: f64 = 4.0 / 3.0;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The Clarke transform of three leg values: α = (2x_a − x_b − x_c)/3, β = (x_b − x_c)/√3 (a
/// common value of the three cancels exactly when they are equal).
pub const fn clarke(x: [f64; 3]) -> C64 {
    C64::new((2.0 * x[0] - x[1] - x[2]) / 3.0, (x[1] - x[2]) / SQRT3)
}

/// The legs of state `s`: +1 where its bit is set, −1 elsewhere.
#[inline]
pub const fn legs(s: u8) -> [f64; 3] {
    LEGS[(s & 0b111) as usize]
}

/// [`legs`] of the eight states, evaluated by the compiler (a lookup, not three branches, in
/// the tick loop).
const LEGS: [[f64; 3]; 8] = {
    let mut v = [[0.0; 3]; 8];
    let mut s = 0;
    while s < 8 {
        v[s] = [leg(s as u8, 0), leg(s as u8, 1), leg(s as u8, 2)];
        s += 1;
    }
    v
};

const fn leg(s: u8, k: u8) -> f64 {
    if s >> k & 1 == 1 {
        1.0
    } else {
        -1.0
    }
}

/// V_s, the Clarke transform of the legs of `s`.
#[inline]
pub fn state_vector(s: u8) -> C64 {
    VECTORS[(s & 0b111) as usize]
}

/// The eight V_s, [`clarke`] of [`legs`] evaluated by the compiler.
const VECTORS: [C64; 8] = {
    let mut v = [C64::new(0.0, 0.0); 8];
    let mut s = 0;
    while s < 8 {
        v[s] = clarke(legs(s as u8));
        s += 1;
    }
    v
};

/// Legs that change from state `from` to `to`.
pub fn transitions(from: u8, to: u8) -> u32 {
    ((from ^ to) & 0b111).count_ones()
}

/// The zero state (000 or 111) reached from `prev` with fewer transitions (never a tie: the
/// two need 3 together).
pub fn zero_state(prev: u8) -> u8 {
    if transitions(prev, 0) <= 1 {
        0
    } else {
        0b111
    }
}

/// The 7 distinct vectors reachable from `prev`: the zero vector (as [`zero_state`]) first,
/// then the six active states.
fn candidates(prev: u8) -> [u8; 7] {
    [zero_state(prev), 1, 2, 3, 4, 5, 6]
}

/// The quantizer's cost of state `s` for the loop output `y` after state `prev`.
pub fn cost(y: C64, prev: u8, s: u8, lambda: f64) -> f64 {
    (y - state_vector(s)).norm_sqr()
        + lambda * ACTIVE_LENGTH * ACTIVE_LENGTH * transitions(prev, s) as f64
}

/// The state of least [`cost`] (the first in [`candidates`]' order on a tie).
pub fn nearest_state(y: C64, prev: u8, lambda: f64) -> u8 {
    let mut best = (f64::INFINITY, 0);
    for s in candidates(prev) {
        let c = cost(y, prev, s, lambda);
        if c < best.0 {
            best = (c, s);
        }
    }
    best.1
}

/// [`nearest_state`] for λ = 0 by projections: every active vector has |V|² = 16/9, so the
/// nearest active one has the largest y·V, and it is nearer than the zero vector iff
/// y·V > 8/9 (|y − V|² < |y|²). Equal to the cost comparison but for the rounding of exact ties.
#[inline]
pub fn nearest_vector(y: C64, prev: u8) -> u8 {
    // Opposite states have exactly opposite vectors (V₆ = −V₁, V₅ = −V₂, V₃ = −V₄), so three
    // products give all six dots, bit for bit, taken in the order s = 1…6.
    let dot = |s: usize| y.re * VECTORS[s].re + y.im * VECTORS[s].im;
    // Selects, not branches (which vector wins is as unpredictable as the noise it shapes), in
    // a tournament that keeps the left one unless the right is strictly larger: the first
    // largest in the order s = 1…6, as a scan finds it, in three comparisons deep, not five
    // (the loop's feedback waits on them every tick).
    let pick = |l: (f64, u8), r: (f64, u8)| if r.0 > l.0 { r } else { l };
    let (d1, d2, d4) = (dot(1), dot(2), dot(4));
    let first = pick(pick((d1, 1), (d2, 2)), pick((-d4, 3), (d4, 4)));
    let (best, state) = pick(first, pick((-d2, 5), (-d1, 6)));
    let zero = 7 * u8::from((prev & 0b111).count_ones() >= 2);
    if best > 8.0 / 9.0 {
        state
    } else {
        zero
    }
}

/// The loop filter H − 1 on complex errors: the last n errors and filter outputs, newest
/// first, in rings written twice (at h and h + n) so that the n newest are one slice.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Filter {
    /// c_k = b_k − a_k and a_k for k = 1…n.
    c: [f64; MAX_VECTOR_ORDER],
    a: [f64; MAX_VECTOR_ORDER],
    n: usize,
    /// The ring position of the newest entry.
    h: usize,
    e: [C64; 2 * MAX_VECTOR_ORDER],
    r: [C64; 2 * MAX_VECTOR_ORDER],
}

impl Filter {
    /// r[n] from the past errors and outputs.
    #[inline]
    fn output(&self) -> C64 {
        let (e, r) = (
            &self.e[self.h..self.h + self.n],
            &self.r[self.h..self.h + self.n],
        );
        let mut acc = C64::new(0.0, 0.0);
        for k in 0..self.n {
            acc += e[k] * self.c[k] - r[k] * self.a[k];
        }
        acc
    }

    /// Shifts in this tick's error and output.
    #[inline]
    fn push(&mut self, e: C64, r: C64) {
        if self.n == 0 {
            return;
        }
        self.h = if self.h == 0 { self.n - 1 } else { self.h - 1 };
        let (h, n) = (self.h, self.n);
        self.e[h] = e;
        self.e[h + n] = e;
        self.r[h] = r;
        self.r[h + n] = r;
    }
}

/// The vector ΔΣ loop (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct VectorModulator {
    filter: Filter,
    /// g_m, m = 1…MAX_LOOKAHEAD: the impulse response of H − 1 (how an error e_i moves the
    /// filter output m ticks later), for the look-ahead's predictions.
    impulse: [f64; MAX_LOOKAHEAD + 1],
    lambda: f64,
    lookahead: usize,
    /// The state of the last tick (000 before the first).
    state: u8,
    /// RMS of the Gaussian dither on each of α and β of the quantizer's input (0 = none), its
    /// seed and generator: part of e, so shaped by H like the quantization error.
    dither: f64,
    seed: i32,
    gauss: Gauss,
}

/// One tick's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VectorTick {
    /// The switching state chosen (bit k = leg k high).
    pub state: u8,
    /// The loop output y before quantizing.
    pub y: C64,
    /// The error e = V_s − y.
    pub e: C64,
}

impl VectorModulator {
    /// The loop for NTF b/a (ascending powers of z⁻¹, b[0] = a[0]), switching penalty λ ≥ 0 and
    /// look-ahead D ≤ [`MAX_LOOKAHEAD`]. Errors name the parameter.
    pub fn new(b: &[f64], a: &[f64], lambda: f64, lookahead: usize) -> Result<Self, String> {
        if !(lambda.is_finite() && lambda >= 0.0) {
            return Err(format!(
                "switching_penalty: must be a finite number >= 0, got {lambda}"
            ));
        }
        if lookahead > MAX_LOOKAHEAD {
            return Err(format!(
                "lookahead: must be in [0, {MAX_LOOKAHEAD}], got {lookahead}"
            ));
        }
        let ntf = crate::Ntf::from_ba(b, a)?;
        let (b, a) = (&ntf.b, &ntf.a);
        let n = b.len().max(a.len()) - 1;
        if n > MAX_VECTOR_ORDER {
            return Err(format!(
                "ntf: order {n} exceeds the vector modulator's maximum {MAX_VECTOR_ORDER}"
            ));
        }
        let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0) / a[0];
        let mut filter = Filter {
            c: [0.0; MAX_VECTOR_ORDER],
            a: [0.0; MAX_VECTOR_ORDER],
            n,
            h: 0,
            e: [C64::new(0.0, 0.0); 2 * MAX_VECTOR_ORDER],
            r: [C64::new(0.0, 0.0); 2 * MAX_VECTOR_ORDER],
        };
        for k in 0..n {
            filter.c[k] = at(b, k + 1) - at(a, k + 1);
            filter.a[k] = at(a, k + 1);
        }
        // g_m: the filter's outputs after a unit error at lag 0 from rest.
        let mut impulse = [0.0; MAX_LOOKAHEAD + 1];
        let mut probe = filter;
        probe.push(C64::new(1.0, 0.0), C64::new(0.0, 0.0));
        for g in impulse.iter_mut().skip(1) {
            let r = probe.output();
            *g = r.re;
            probe.push(C64::new(0.0, 0.0), r);
        }
        Ok(VectorModulator {
            filter,
            impulse,
            lambda,
            lookahead,
            state: 0,
            dither: 0.0,
            seed: 0,
            gauss: Gauss::new(0),
        })
    }

    /// The same loop with Gaussian dither of RMS `dither` per component, generator `seed`.
    pub fn with_dither(mut self, dither: f64, seed: i32) -> Result<Self, String> {
        if !(dither.is_finite() && dither >= 0.0) {
            return Err(format!(
                "dither: must be a finite number >= 0, got {dither}"
            ));
        }
        self.dither = dither;
        self.seed = seed;
        self.gauss = Gauss::new(seed);
        Ok(self)
    }

    /// The loop filter back at rest and the dither's generator reseeded, the switching state
    /// kept (the legs stay where they are, so the next tick's transitions count from it): the
    /// recovery from an overload.
    pub fn reset(&mut self) {
        self.filter.e = [C64::new(0.0, 0.0); 2 * MAX_VECTOR_ORDER];
        self.filter.r = [C64::new(0.0, 0.0); 2 * MAX_VECTOR_ORDER];
        self.filter.h = 0;
        self.gauss = Gauss::new(self.seed);
    }

    /// The switching penalty λ from the next tick on (validated as in [`VectorModulator::new`]).
    pub fn set_switching_penalty(&mut self, lambda: f64) -> Result<(), String> {
        VectorModulator::new(&[1.0], &[1.0], lambda, 0)?;
        self.lambda = lambda;
        Ok(())
    }

    /// Switches to the FIR NTF b (b[0] = 1) without losing the error memory: the filter
    /// output becomes what the new H − 1 makes of the last errors, as if it had always been in
    /// force. Only between FIR NTFs (an IIR state also holds its poles' past outputs, which no
    /// past error determines alone); the new order may differ, errors older than the old
    /// order are taken as 0.
    pub fn retarget(&mut self, b: &[f64]) -> Result<(), String> {
        let old = &self.filter;
        if old.a[..old.n].iter().any(|&a| a != 0.0) {
            return Err("ntf: only an FIR NTF can be replaced during a run".into());
        }
        let next = VectorModulator::new(b, &[1.0], self.lambda, self.lookahead)?;
        let mut f = next.filter;
        for k in 0..f.n {
            let e = if k < old.n {
                old.e[old.h + k]
            } else {
                C64::new(0.0, 0.0)
            };
            f.e[k] = e;
            f.e[k + f.n] = e;
        }
        self.filter = f;
        self.impulse = next.impulse;
        Ok(())
    }

    /// Length of [`VectorModulator::state`]: the n newest errors and filter outputs (α, β
    /// each, newest first), the last switching state, the dither's generator.
    pub fn state_len(&self) -> usize {
        4 * self.filter.n + 1 + Gauss::STATE_LEN
    }

    /// The complete dynamic state, as finite f64 values.
    pub fn dynamic_state(&self) -> Vec<f64> {
        let f = &self.filter;
        let mut v = Vec::with_capacity(self.state_len());
        for ring in [&f.e, &f.r] {
            for z in &ring[f.h..f.h + f.n] {
                v.extend_from_slice(&[z.re, z.im]);
            }
        }
        v.push(self.state as f64);
        self.gauss.save(&mut v);
        v
    }

    /// Restores a [`VectorModulator::dynamic_state`] of a loop with the same NTF; validated
    /// first, left unchanged on error.
    pub fn set_dynamic_state(&mut self, st: &[f64]) -> Result<(), String> {
        if st.len() != self.state_len() {
            return Err(format!(
                "state: expected {} values, got {}",
                self.state_len(),
                st.len()
            ));
        }
        let n = self.filter.n;
        let (history, rest) = st.split_at(4 * n);
        if history.iter().any(|x| !x.is_finite()) {
            return Err("state: non-finite loop filter history".into());
        }
        let s = rest[0];
        if !(0.0..8.0).contains(&s) || s.fract() != 0.0 {
            return Err(format!("state: switching state must be 0..7, got {s}"));
        }
        let gauss = Gauss::load(&rest[1..])?;
        let mut f = self.filter;
        f.h = 0;
        for k in 0..n {
            let e = C64::new(history[2 * k], history[2 * k + 1]);
            let r = C64::new(history[2 * (n + k)], history[2 * (n + k) + 1]);
            f.e[k] = e;
            f.e[k + n] = e;
            f.r[k] = r;
            f.r[k + n] = r;
        }
        self.filter = f;
        self.state = s as u8;
        self.gauss = gauss;
        Ok(())
    }

    /// The legs' state before the next tick (before the first: where the inverter starts),
    /// from which its transitions and the zero vector's choice count.
    pub fn start_at(&mut self, s: u8) {
        self.state = s & 0b111;
    }

    /// The state of the last tick.
    pub fn state(&self) -> u8 {
        self.state
    }

    /// One tick with the reference `u` (αβ, units of the rail).
    #[inline(always)]
    pub fn tick(&mut self, u: C64) -> VectorTick {
        let r = self.filter.output();
        let y = u + r;
        let d = if self.dither > 0.0 {
            let (x, z) = (self.gauss.next(), self.gauss.next());
            C64::new(self.dither * x, self.dither * z)
        } else {
            C64::new(0.0, 0.0)
        };
        let s = if self.lookahead == 0 && self.lambda == 0.0 {
            nearest_vector(y + d, self.state)
        } else if self.lookahead == 0 {
            nearest_state(y + d, self.state, self.lambda)
        } else {
            self.best_first_state(u, r, d)
        };
        let e = state_vector(s) - y;
        self.filter.push(e, r);
        self.state = s;
        VectorTick { state: s, y, e }
    }

    /// The first state of the sequence of lookahead + 1 states of least summed cost, the loop
    /// predicted with `u` held (r: this tick's filter output, `dither` this tick's dither on
    /// the decision). By superposition the filter
    /// output j ticks ahead is z_j (its response to the past, future errors 0) plus
    /// Σ_{i<j} g_{j−i}·e_i, so a candidate sequence needs only its own errors, not a copy of
    /// the filter per branch.
    fn best_first_state(&self, u: C64, r: C64, dither: C64) -> u8 {
        let d = self.lookahead;
        let mut z = [C64::new(0.0, 0.0); MAX_LOOKAHEAD + 1];
        z[0] = r;
        let mut free = self.filter;
        free.push(C64::new(0.0, 0.0), r);
        for zj in z.iter_mut().take(d + 1).skip(1) {
            *zj = free.output();
            free.push(C64::new(0.0, 0.0), *zj);
        }
        let mut errors = [C64::new(0.0, 0.0); MAX_LOOKAHEAD + 1];
        let mut best = (f64::INFINITY, 0u8);
        for s in candidates(self.state) {
            // the dither moves this tick's decision, not the loop's predictions
            let c = cost(u + r + dither, self.state, s, self.lambda);
            if c >= best.0 {
                continue;
            }
            errors[0] = state_vector(s) - (u + r);
            let total = c + self.search(&z, &mut errors, u, s, 1, best.0 - c);
            if total < best.0 {
                best = (total, s);
            }
        }
        best.1
    }

    /// The least cost of the states j…lookahead after `prev`, given the errors of the states
    /// before j, among the sequences cheaper than `bound`, or infinity if there is none (branch
    /// and bound). Always the cost of a sequence, never the bound itself: a bound handed back
    /// would compare against the caller's best with the rounding of its own subtraction.
    fn search(&self, z: &[C64], errors: &mut [C64], u: C64, prev: u8, j: usize, bound: f64) -> f64 {
        if j > self.lookahead {
            return 0.0;
        }
        let mut r = z[j];
        for (i, e) in errors.iter().enumerate().take(j) {
            r += e * self.impulse[j - i];
        }
        let y = u + r;
        let mut best = f64::INFINITY;
        for s in candidates(prev) {
            let limit = best.min(bound);
            let c = cost(y, prev, s, self.lambda);
            if c >= limit {
                continue;
            }
            errors[j] = state_vector(s) - y;
            let total = c + self.search(z, errors, u, s, j + 1, limit - c);
            if total < best {
                best = total;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delsig::synthesize_ntf;

    /// A small deterministic generator of references inside a disc of radius `radius`.
    fn references(count: usize, radius: f64, seed: u64) -> Vec<C64> {
        let mut x = seed;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..count)
            .map(|_| C64::from_polar(radius * next().sqrt(), 2.0 * std::f64::consts::PI * next()))
            .collect()
    }

    #[test]
    fn the_states_are_six_active_vectors_and_two_zeros() {
        for s in 0..8u8 {
            let v = state_vector(s);
            if s == 0 || s == 7 {
                assert_eq!(v, C64::new(0.0, 0.0));
            } else {
                assert!((v.norm() - ACTIVE_LENGTH).abs() < 1e-15, "{s}: {v}");
                let sixths = v.arg() / (std::f64::consts::PI / 3.0);
                assert!((sixths - sixths.round()).abs() < 1e-12, "{s}: {v}");
            }
        }
        // the transform of a common value vanishes exactly
        assert_eq!(clarke([0.3, 0.3, 0.3]), C64::new(0.0, 0.0));
    }

    /// What nearest_vector's three products rely on: opposite states' vectors are exact
    /// negations, and the three-product choice is the six-product one on random inputs.
    #[test]
    fn opposite_states_have_exactly_opposite_vectors() {
        for s in 1..7u8 {
            assert_eq!(state_vector(7 - s), -state_vector(s));
        }
        for y in references(20_000, 1.6, 13) {
            let mut best = (f64::NEG_INFINITY, 0u8);
            for s in 1..7u8 {
                let v = state_vector(s);
                let d = y.re * v.re + y.im * v.im;
                if d > best.0 {
                    best = (d, s);
                }
            }
            let s = if best.0 > 8.0 / 9.0 {
                best.1
            } else {
                zero_state(3)
            };
            assert_eq!(nearest_vector(y, 3), s, "{y}");
        }
    }

    #[test]
    fn the_zero_vector_is_the_zero_state_with_fewer_transitions() {
        assert_eq!(zero_state(0b011), 0b111);
        assert_eq!(zero_state(0b100), 0);
        assert_eq!(zero_state(0), 0);
        assert_eq!(zero_state(0b111), 0b111);
        // a reference at the origin from state 110 goes to 111 (one leg), not 000 (two)
        assert_eq!(nearest_state(C64::new(0.0, 0.0), 0b110, 0.0), 0b111);
    }

    /// Order 1, H = 1 − z⁻¹, is the hexagon integrator x ← x + u − V, V the nearest vector to
    /// x + u (written out here on its own).
    #[test]
    fn order_one_is_the_hexagon_integrator() {
        let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
        let (mut x, mut prev) = (C64::new(0.0, 0.0), 0u8);
        for u in references(20_000, 1.1, 7) {
            let w = x + u;
            let s = nearest_state(w, prev, 0.0);
            x = w - state_vector(s);
            prev = s;
            assert_eq!(m.tick(u).state, s);
        }
    }

    /// A constant reference: the integrator's state stays bounded, so the mean vector over N
    /// ticks is the reference within that bound / N; for u = V₁/3 the sequence is periodic
    /// (0, V₁, 0) and its mean over the period is u exactly.
    #[test]
    fn a_constant_reference_is_the_mean_of_its_vectors() {
        let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
        let u = state_vector(1) / 3.0;
        let period: Vec<u8> = (0..3).map(|_| m.tick(u).state).collect();
        let sum: C64 = period.iter().map(|&s| state_vector(s)).sum();
        assert!((sum / 3.0 - u).norm() < 1e-15, "{period:?}");
        for (u, n) in [
            (C64::new(0.41, -0.27), 10_000),
            (C64::new(-0.9, 0.3), 30_000),
        ] {
            let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
            let sum: C64 = (0..n).map(|_| state_vector(m.tick(u).state)).sum();
            // |x| stays within the hexagon's circumradius (4/3) of the origin
            assert!(
                (sum / n as f64 - u).norm() <= ACTIVE_LENGTH / n as f64,
                "{u}"
            );
        }
    }

    /// V = U + H·E in αβ on random references, for the hexagon integrator, a DELSIG NTF and an
    /// FIR NTF, with and without penalty and look-ahead (the identity holds for any choice).
    #[test]
    fn the_vectors_are_the_reference_plus_the_shaped_error() {
        let (b4, a4) = synthesize_ntf(4, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        let cases: Vec<(Vec<f64>, Vec<f64>, f64, usize)> = vec![
            (vec![1.0, -1.0], vec![1.0], 0.0, 0),
            (b4.clone(), a4.clone(), 0.0, 0),
            (b4, a4, 0.05, 2),
            (vec![1.0, -1.6, 0.7], vec![1.0], 0.0, 1),
        ];
        for (b, a, lambda, d) in cases {
            let mut m = VectorModulator::new(&b, &a, lambda, d).unwrap();
            let u = references(3000, 0.5, 3);
            let (mut v, mut e) = (Vec::new(), Vec::new());
            for &x in &u {
                let t = m.tick(x);
                v.push(state_vector(t.state));
                e.push(t.e);
            }
            // H·E by direct-form filtering of the errors, written out here
            let mut he = vec![C64::new(0.0, 0.0); e.len()];
            for n in 0..e.len() {
                let mut acc = C64::new(0.0, 0.0);
                for (k, bk) in b.iter().enumerate().take(n + 1) {
                    acc += e[n - k] * *bk;
                }
                for (k, ak) in a.iter().enumerate().skip(1).take(n) {
                    acc -= he[n - k] * *ak;
                }
                he[n] = acc / a[0];
            }
            let worst = (0..u.len())
                .map(|n| (v[n] - u[n] - he[n]).norm())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "b = {b:?}: |V − U − H·E| up to {worst:e}");
        }
    }

    /// The legs' common value does not change a state's differential voltages, and a common
    /// value added to the leg references (exact here: dyadic numbers) changes no state.
    #[test]
    fn the_zero_sequence_of_the_reference_has_no_effect() {
        let legs_ref = |k: usize| {
            let t = k as f64 / 64.0;
            [
                0.5 * (t / 8.0).sin(),
                0.5 * (t / 8.0 - 2.0).sin(),
                0.5 * (t / 8.0 + 2.0).sin(),
            ]
            .map(|x| (x * 1024.0).round() / 1024.0)
        };
        let mut plain = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
        let mut shifted = plain.clone();
        for k in 0..5000 {
            let x = legs_ref(k);
            let v0 = ((k % 7) as f64 - 3.0) / 16.0;
            let s = plain.tick(clarke(x)).state;
            assert_eq!(shifted.tick(clarke(x.map(|c| c + v0))).state, s, "tick {k}");
        }
        for s in 0..8u8 {
            let l = legs(s);
            let lifted = l.map(|x| x + 0.25);
            assert_eq!(clarke(l), clarke(lifted), "{s}");
        }
    }

    #[test]
    fn a_switching_penalty_trades_error_for_fewer_transitions() {
        let u: Vec<C64> = (0..20_000)
            .map(|k| C64::from_polar(0.8, 2.0 * std::f64::consts::PI * k as f64 / 2000.0))
            .collect();
        let run = |lambda: f64| {
            let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], lambda, 0).unwrap();
            let mut prev = 0;
            let mut count = 0;
            for &x in &u {
                let s = m.tick(x).state;
                count += transitions(prev, s);
                prev = s;
            }
            count
        };
        let (free, penalized) = (run(0.0), run(0.2));
        assert!(
            penalized < free,
            "{penalized} transitions with λ = 0.2, {free} without"
        );
    }

    #[test]
    fn look_ahead_zero_is_the_nearest_vector_and_d_steps_differ() {
        let (b, a) = synthesize_ntf(2, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        let mut d0 = VectorModulator::new(&b, &a, 0.0, 0).unwrap();
        let mut d2 = VectorModulator::new(&b, &a, 0.0, 2).unwrap();
        let mut reference = VectorModulator::new(&b, &a, 0.0, 0).unwrap();
        let mut differ = 0;
        for u in references(5000, 0.7, 11) {
            let t = d0.tick(u);
            let r = reference.filter.output();
            assert_eq!(t.state, nearest_state(u + r, reference.state, 0.0));
            reference.tick(u);
            differ += (d2.tick(u).state != t.state) as usize;
        }
        assert!(
            differ > 0,
            "look-ahead 2 chose as the nearest vector on every tick"
        );
    }

    /// One tick with the state `s` imposed: its cost and the loop after it.
    fn forced(m: &mut VectorModulator, u: C64, s: u8) -> f64 {
        let r = m.filter.output();
        let y = u + r;
        let c = cost(y, m.state, s, m.lambda);
        m.filter.push(state_vector(s) - y, r);
        m.state = s;
        c
    }

    /// Look-ahead D against the exhaustive search over every sequence of D + 1 vectors (no
    /// pruning): the first state of the cheapest sequence.
    #[test]
    fn look_ahead_picks_the_first_state_of_the_cheapest_sequence() {
        let (b, a) = synthesize_ntf(3, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        for (d, lambda) in [(1, 0.0), (2, 0.0), (2, 0.1)] {
            let mut m = VectorModulator::new(&b, &a, lambda, d).unwrap();
            for u in references(400, 0.7, 5) {
                // the cheapest sequence starting with each first state
                let mut by_first = [f64::INFINITY; 8];
                let mut stack = vec![(m.clone(), 0.0, None::<u8>, 0usize)];
                while let Some((state, acc, first, depth)) = stack.pop() {
                    if depth == d + 1 {
                        let f = first.unwrap() as usize;
                        by_first[f] = by_first[f].min(acc);
                        continue;
                    }
                    for s in candidates(state.state) {
                        let mut next = state.clone();
                        let c = forced(&mut next, u, s);
                        stack.push((next, acc + c, first.or(Some(s)), depth + 1));
                    }
                }
                let cheapest = by_first.iter().cloned().fold(f64::INFINITY, f64::min);
                let got = m.tick(u).state;
                assert!(
                    by_first[got as usize] <= cheapest * (1.0 + 1e-12),
                    "D = {d}, λ = {lambda}: chose {got} ({}), the cheapest costs {cheapest}",
                    by_first[got as usize]
                );
            }
        }
    }

    /// ns per tick for order 1 and 4 and look-ahead 0…3 (a 50 Hz reference of 0.8 at 100 kHz),
    /// beside a per-leg tick's figure (`cargo test --release -p deltasigma bench_vector --
    /// --ignored --nocapture`).
    #[test]
    #[ignore]
    fn bench_vector_tick() {
        let (b4, a4) = synthesize_ntf(4, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        let u: Vec<C64> = (0..2000)
            .map(|k| C64::from_polar(0.8, 2.0 * std::f64::consts::PI * k as f64 / 2000.0))
            .collect();
        for (name, b, a) in [
            ("order 1", vec![1.0, -1.0], vec![1.0]),
            ("DELSIG 4", b4, a4),
        ] {
            for d in 0..=3 {
                let mut m = VectorModulator::new(&b, &a, 0.0, d).unwrap();
                let ticks = if d < 2 { 2_000_000 } else { 200_000 };
                let t0 = std::time::Instant::now();
                let mut acc = 0u32;
                for k in 0..ticks {
                    acc += m.tick(std::hint::black_box(u[k % 2000])).state as u32;
                }
                let ns = t0.elapsed().as_secs_f64() * 1e9 / ticks as f64;
                eprintln!("{name}, look-ahead {d}: {ns:.1} ns/tick ({acc})");
            }
        }
    }

    /// The projection test picks the state of least cost (a state of equal cost to rounding
    /// where two are tied).
    #[test]
    fn the_nearest_vector_by_projection_is_the_cheapest() {
        for (k, y) in references(100_000, 1.6, 17).into_iter().enumerate() {
            let prev = (k % 8) as u8;
            let (fast, full) = (nearest_vector(y, prev), nearest_state(y, prev, 0.0));
            let (cf, cs) = (cost(y, prev, fast, 0.0), cost(y, prev, full, 0.0));
            assert!(
                fast == full || (cf - cs).abs() <= 1e-12 * cs.max(1e-300),
                "{y}: {fast} against {full}"
            );
        }
        // on the boundary between V1 and the zero vector (y·V1 = 8/9) the zero vector wins, as in
        // the cost comparison's order
        assert_eq!(nearest_vector(C64::new(2.0 / 3.0, 0.0), 0), 0);
        assert_eq!(nearest_state(C64::new(2.0 / 3.0, 0.0), 0, 0.0), 0);
    }

    #[test]
    fn a_saved_state_continues_bit_identically() {
        let (b, a) = synthesize_ntf(3, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        for (lambda, d, dither) in [(0.0, 0, 0.0), (0.05, 1, 0.02), (0.0, 0, 0.1)] {
            let mut m = VectorModulator::new(&b, &a, lambda, d)
                .unwrap()
                .with_dither(dither, 9)
                .unwrap();
            let u = references(4000, 0.6, 21);
            for &x in &u[..1500] {
                m.tick(x);
            }
            let st = m.dynamic_state();
            assert_eq!(st.len(), m.state_len());
            let tail: Vec<VectorTick> = u[1500..].iter().map(|&x| m.tick(x)).collect();
            let mut fresh = VectorModulator::new(&b, &a, lambda, d)
                .unwrap()
                .with_dither(dither, 9)
                .unwrap();
            fresh.set_dynamic_state(&st).unwrap();
            let again: Vec<VectorTick> = u[1500..].iter().map(|&x| fresh.tick(x)).collect();
            assert_eq!(tail, again);
            // reset = a new loop whose legs start where the old ones are
            m.reset();
            let mut new = VectorModulator::new(&b, &a, lambda, d)
                .unwrap()
                .with_dither(dither, 9)
                .unwrap();
            new.state = m.state();
            let (x, y): (Vec<_>, Vec<_>) = u.iter().map(|&x| (m.tick(x), new.tick(x))).unzip();
            assert_eq!(x, y);
        }
        // corrupt states are refused, naming what, and change nothing
        let mut m = VectorModulator::new(&b, &a, 0.0, 0).unwrap();
        m.tick(C64::new(0.3, 0.1));
        let good = m.dynamic_state();
        let before = m.clone();
        for (k, bad) in [(0, f64::NAN), (4 * 3, 8.0), (4 * 3, 2.5), (4 * 3 + 1, -1.0)] {
            let mut st = good.clone();
            st[k] = bad;
            assert!(m.set_dynamic_state(&st).unwrap_err().starts_with("state:"));
            assert_eq!(m, before);
        }
        assert!(m.set_dynamic_state(&good[1..]).is_err());
    }

    /// Dither changes the states but not V = U + H·E (it is part of e), and a seed repeats it.
    #[test]
    fn dither_is_shaped_and_reproducible() {
        let run = |dither: f64, seed: i32| {
            let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0)
                .unwrap()
                .with_dither(dither, seed)
                .unwrap();
            references(5000, 0.8, 4)
                .into_iter()
                .map(|u| m.tick(u))
                .collect::<Vec<_>>()
        };
        let (plain, d1, d1_again, d2) = (run(0.0, 1), run(0.05, 1), run(0.05, 1), run(0.05, 2));
        assert_eq!(d1, d1_again);
        assert_ne!(d1, d2);
        assert_ne!(plain, d1);
        // order 1: V = U + E − E(z⁻¹), so Σ(V − U) telescopes to the last error
        let u = references(5000, 0.8, 4);
        let sum: C64 = d1
            .iter()
            .zip(&u)
            .map(|(t, &x)| state_vector(t.state) - x)
            .sum();
        assert!((sum - d1.last().unwrap().e).norm() < 1e-9);
        assert!(VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0)
            .unwrap()
            .with_dither(-1.0, 0)
            .unwrap_err()
            .starts_with("dither:"));
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = VectorModulator::new(&[1.0, -1.0], &[1.0], -0.1, 0).unwrap_err();
        assert!(e.starts_with("switching_penalty:"), "{e}");
        let e = VectorModulator::new(&[1.0, -1.0], &[1.0], f64::NAN, 0).unwrap_err();
        assert!(e.starts_with("switching_penalty:"), "{e}");
        let e = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, MAX_LOOKAHEAD + 1).unwrap_err();
        assert!(e.starts_with("lookahead:"), "{e}");
        assert!(VectorModulator::new(&[1.0; 20], &[1.0], 0.0, 0).is_err());
    }

    /// A new FIR NTF takes over with the error memory: the next outputs are those of a loop
    /// that had always run the new NTF on the same errors; an IIR loop refuses.
    #[test]
    fn retarget_keeps_the_error_memory() {
        let old = [1.0, -1.5, 0.6];
        // the same order, and one more (whose oldest error the old loop did not keep: 0)
        for (new, kept) in [(vec![1.0, -1.2, 0.3], 2), (vec![1.0, -1.2, 0.3, 0.05], 2)] {
            let mut m = VectorModulator::new(&old, &[1.0], 0.0, 0).unwrap();
            let ticks: Vec<VectorTick> = references(50, 0.7, 3)
                .into_iter()
                .map(|u| m.tick(u))
                .collect();
            m.retarget(&new).unwrap();
            // r = Σ b_k e[n − k] over the newest errors (newest first)
            let e: Vec<C64> = ticks.iter().rev().map(|t| t.e).collect();
            let r: C64 = (1..=kept).map(|k| e[k - 1] * new[k]).sum();
            let u = C64::new(0.2, -0.1);
            assert!((m.tick(u).y - (u + r)).norm() < 1e-15);
        }
        let (b, a) = synthesize_ntf(2, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        let mut iir = VectorModulator::new(&b, &a, 0.0, 0).unwrap();
        assert!(iir.retarget(&old).unwrap_err().contains("only an FIR"));
    }

    #[test]
    fn switching_penalty_is_validated_when_tuned() {
        let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
        assert!(m
            .set_switching_penalty(-1.0)
            .unwrap_err()
            .starts_with("switching_penalty"));
        assert!(m.set_switching_penalty(f64::NAN).is_err());
        m.set_switching_penalty(0.25).unwrap();
        assert_eq!(m.lambda, 0.25);
    }
}
