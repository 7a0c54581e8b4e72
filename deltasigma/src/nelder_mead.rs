//! Nelder–Mead's simplex search restricted to a box [lo, hi]ⁿ by projecting every trial point
//! (the bounds of DELSIG's fmincon call), with the standard coefficients (reflection 1,
//! expansion 2, contraction ½, shrink ½). Small problems only (n ≤ 4 in the designs).

/// Steps at most (the designs stop after a few hundred).
const MAX_STEPS: usize = 4000;

/// Side of the first simplex: x0 and x0 ± STEP·e_i.
const STEP: f64 = 0.05;

/// The minimizer of f over [lo, hi]ⁿ from x0: stops when the simplex has shrunk below 1e-11
/// and its values agree to 1e-12, or after MAX_STEPS.
pub(crate) fn nelder_mead_box(f: impl Fn(&[f64]) -> f64, x0: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut s = Simplex::new(&f, x0, lo, hi);
    for _ in 0..MAX_STEPS {
        s.sort();
        if s.converged() {
            break;
        }
        s.step(&f);
    }
    s.into_best()
}

/// What one step did to the worst vertex (or to all but the best).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Reflection,
    Expansion,
    OutsideContraction,
    InsideContraction,
    Shrink,
}

/// n + 1 vertices in the box and their values.
#[derive(Clone)]
struct Simplex {
    points: Vec<Vec<f64>>,
    values: Vec<f64>,
    lo: f64,
    hi: f64,
}

impl Simplex {
    /// x0 and, for each coordinate, x0 + STEP·e_i (or − STEP·e_i if that leaves the box).
    fn new(f: &impl Fn(&[f64]) -> f64, x0: &[f64], lo: f64, hi: f64) -> Simplex {
        let mut s = Simplex {
            points: Vec::with_capacity(x0.len() + 1),
            values: Vec::new(),
            lo,
            hi,
        };
        s.points.push(s.clamp(x0.to_vec()));
        for i in 0..x0.len() {
            let mut v = x0.to_vec();
            v[i] = if v[i] + STEP <= hi {
                v[i] + STEP
            } else {
                v[i] - STEP
            };
            s.points.push(s.clamp(v));
        }
        s.values = s.points.iter().map(|v| f(v)).collect();
        s
    }

    fn clamp(&self, v: Vec<f64>) -> Vec<f64> {
        v.into_iter().map(|t| t.clamp(self.lo, self.hi)).collect()
    }

    /// a + t(b − a), projected.
    fn combo(&self, a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
        self.clamp(
            a.iter()
                .zip(b)
                .map(|(&ai, &bi)| ai + t * (bi - ai))
                .collect(),
        )
    }

    /// Vertices in increasing value (stable: ties keep their order).
    fn sort(&mut self) {
        let mut idx: Vec<usize> = (0..self.points.len()).collect();
        idx.sort_by(|&i, &j| self.values[i].total_cmp(&self.values[j]));
        self.points = idx.iter().map(|&i| self.points[i].clone()).collect();
        self.values = idx.iter().map(|&i| self.values[i]).collect();
    }

    /// Sorted: every vertex within 1e-11 of the best (each coordinate) and all values
    /// within 1e-12.
    fn converged(&self) -> bool {
        let n = self.points.len() - 1;
        let size = self.points[1..]
            .iter()
            .flat_map(|v| v.iter().zip(&self.points[0]).map(|(a, b)| (a - b).abs()))
            .fold(0.0f64, f64::max);
        size < 1e-11 && (self.values[n] - self.values[0]).abs() < 1e-12
    }

    /// One step on a sorted simplex: the worst vertex w reflected through the centroid c of
    /// the others (c − (w − c)), then, by the reflected value fr: better than the best, the
    /// expansion c − 2(w − c) if better still; better than the second worst, the reflection;
    /// better than the worst, the outside contraction c − ½(w − c), else the inside one
    /// c + ½(w − c), either kept only if better than both fr and the worst; else every vertex
    /// halfway towards the best.
    fn step(&mut self, f: &impl Fn(&[f64]) -> f64) -> Step {
        let n = self.points.len() - 1;
        let centroid: Vec<f64> = (0..n)
            .map(|k| self.points[..n].iter().map(|v| v[k]).sum::<f64>() / n as f64)
            .collect();
        let worst = self.points[n].clone();
        let xr = self.combo(&centroid, &worst, -1.0);
        let fr = f(&xr);
        if fr < self.values[0] {
            let xe = self.combo(&centroid, &worst, -2.0);
            let fe = f(&xe);
            if fe < fr {
                self.replace_worst(xe, fe);
                return Step::Expansion;
            }
            self.replace_worst(xr, fr);
            return Step::Reflection;
        }
        if fr < self.values[n - 1] {
            self.replace_worst(xr, fr);
            return Step::Reflection;
        }
        let (t, kind) = if fr < self.values[n] {
            (-0.5, Step::OutsideContraction)
        } else {
            (0.5, Step::InsideContraction)
        };
        let xc = self.combo(&centroid, &worst, t);
        let fc = f(&xc);
        if fc < self.values[n].min(fr) {
            self.replace_worst(xc, fc);
            return kind;
        }
        let best = self.points[0].clone();
        for i in 1..=n {
            self.points[i] = self.combo(&best, &self.points[i], 0.5);
            self.values[i] = f(&self.points[i]);
        }
        Step::Shrink
    }

    fn replace_worst(&mut self, x: Vec<f64>, fx: f64) {
        let n = self.points.len() - 1;
        self.points[n] = x;
        self.values[n] = fx;
    }

    /// The vertex of least value (the first of equal ones).
    fn into_best(mut self) -> Vec<f64> {
        let best = (0..self.values.len())
            .min_by(|&i, &j| self.values[i].total_cmp(&self.values[j]))
            .unwrap_or(0);
        self.points.swap_remove(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_quadratics_minimum_inside_the_box_and_on_its_edge() {
        // f = (x − c)ᵀ A (x − c), A positive definite: the minimum c inside [0, 1]², to the
        // simplex's own tolerance; a separable one centred outside, at (1.2, 0.4): (1, 0.4).
        let inside = |x: &[f64]| {
            let (a, b) = (x[0] - 0.3, x[1] - 0.7);
            a * a + 2.0 * b * b + 0.5 * a * b
        };
        let x = nelder_mead_box(inside, &[0.5, 0.5], 0.0, 1.0);
        assert!(
            (x[0] - 0.3).abs() < 1e-9 && (x[1] - 0.7).abs() < 1e-9,
            "{x:?}"
        );
        let outside = |x: &[f64]| (x[0] - 1.2).powi(2) + (x[1] - 0.4).powi(2);
        let x = nelder_mead_box(outside, &[0.98, 0.9], 0.0, 1.0);
        assert!(x[0] == 1.0 && (x[1] - 0.4).abs() < 1e-9, "{x:?}");
        // one variable, from the upper bound (its first step goes down)
        let x = nelder_mead_box(|x: &[f64]| (x[0] - 0.25).powi(2), &[1.0], 0.0, 1.0);
        assert!((x[0] - 0.25).abs() < 1e-9, "{x:?}");
    }

    /// x0, then a step of 0.05 along each axis, downwards where upwards leaves the box.
    #[test]
    fn the_first_simplex_steps_along_each_axis_inside_the_box() {
        let f = |x: &[f64]| x[0] + 10.0 * x[1];
        let s = Simplex::new(&f, &[0.5, 0.98], 0.0, 1.0);
        let want = vec![
            vec![0.5, 0.98],
            vec![0.5 + STEP, 0.98],
            vec![0.5, 0.98 - STEP],
        ];
        assert_eq!(s.values, want.iter().map(|v| f(v)).collect::<Vec<_>>());
        assert_eq!(s.points, want);
    }

    /// The search stops on its own test, long before the step bound: a quadratic in two
    /// variables is done in a few hundred evaluations, its last simplex within the tolerances.
    #[test]
    fn the_search_stops_when_the_simplex_has_collapsed() {
        let calls = std::cell::Cell::new(0usize);
        let f = |x: &[f64]| {
            calls.set(calls.get() + 1);
            (x[0] - 0.3).powi(2) + 2.0 * (x[1] - 0.7).powi(2)
        };
        let x = nelder_mead_box(f, &[0.5, 0.5], 0.0, 1.0);
        assert!(
            (x[0] - 0.3).abs() < 1e-9 && (x[1] - 0.7).abs() < 1e-9,
            "{x:?}"
        );
        assert!(calls.get() < 1000, "{} evaluations", calls.get());
    }

    fn simplex(points: Vec<Vec<f64>>, values: Vec<f64>) -> Simplex {
        Simplex {
            points,
            values,
            lo: -10.0,
            hi: 10.0,
        }
    }

    /// Converged: every coordinate strictly within 1e-11 of the best vertex's and the values
    /// strictly within 1e-12, wherever the simplex lies.
    #[test]
    fn converged_means_strictly_inside_both_tolerances() {
        let at = |p: [f64; 2], v: [f64; 2]| simplex(vec![vec![p[0]], vec![p[1]]], v.to_vec());
        assert!(at([0.0, 0.0], [1.0, 1.0]).converged());
        assert!(at([3.0, 3.0 + 5e-12], [2.0, 2.0 + 5e-13]).converged());
        assert!(!at([0.0, 1e-11], [1.0, 1.0]).converged(), "size 1e-11");
        assert!(
            !at([0.0, 0.0], [0.0, 1e-12]).converged(),
            "values 1e-12 apart"
        );
        assert!(!at([3.0, 3.0 + 2e-11], [2.0, 2.0]).converged());
        assert!(!at([3.0, 3.0], [2.0, 2.0 + 2e-12]).converged());
    }

    /// A trial point of equal value is no improvement: an expansion only as good as the
    /// reflection is not taken, and a reflection only as good as the worst vertex contracts
    /// inside. One variable, vertices 0.5 (best) and 0.75: the reflection is 0.25, the
    /// expansion 0, the contractions 0.375 (outside) and 0.625 (inside).
    #[test]
    fn a_tie_is_no_improvement() {
        let shelf = |x: &[f64]| x[0].max(0.25);
        let bowl = |x: &[f64]| (x[0] - 0.5).powi(2);
        for (f, kind, moved_to) in [
            (&shelf as &dyn Fn(&[f64]) -> f64, Step::Reflection, 0.25),
            (&bowl, Step::InsideContraction, 0.625),
        ] {
            let mut s = simplex(vec![vec![0.5], vec![0.75]], vec![f(&[0.5]), f(&[0.75])]);
            assert_eq!(textbook_step(&s, f).0, kind);
            assert_eq!(s.step(&f), kind);
            assert_eq!(s.points, vec![vec![0.5], vec![moved_to]]);
        }
    }

    /// Nelder–Mead's step as Lagarias, Reeds, Wright & Wright (1998) state it, written from
    /// that statement: x̄ the centroid of the n best, x_r = x̄ + (x̄ − x_w); f_r < f_1: the
    /// expansion x_e = x̄ + 2(x̄ − x_w) if f_e < f_r, else x_r; f_r < f_n: x_r; f_r < f_w:
    /// x̄ + ½(x̄ − x_w) if better than f_r; else x̄ − ½(x̄ − x_w) if better than f_w; otherwise
    /// every vertex to x_1 + ½(x_i − x_1). Every trial point is projected on the box.
    fn textbook_step(s: &Simplex, f: &dyn Fn(&[f64]) -> f64) -> (Step, Vec<Vec<f64>>) {
        let n = s.points.len() - 1;
        let proj =
            |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|t| t.clamp(s.lo, s.hi)).collect() };
        let mut c = vec![0.0; n];
        for p in &s.points[..n] {
            for k in 0..n {
                c[k] += p[k];
            }
        }
        let c: Vec<f64> = c.iter().map(|v| v / n as f64).collect();
        let w = &s.points[n];
        let along = |t: f64| proj((0..n).map(|k| c[k] + t * (c[k] - w[k])).collect());
        let mut pts = s.points.clone();
        let (xr, fw, f1, fn_) = (along(1.0), s.values[n], s.values[0], s.values[n - 1]);
        let fr = f(&xr);
        let kind = if fr < f1 {
            let xe = along(2.0);
            if f(&xe) < fr {
                pts[n] = xe;
                Step::Expansion
            } else {
                pts[n] = xr;
                Step::Reflection
            }
        } else if fr < fn_ {
            pts[n] = xr;
            Step::Reflection
        } else {
            let (xc, kind, limit) = if fr < fw {
                (along(0.5), Step::OutsideContraction, fr)
            } else {
                (along(-0.5), Step::InsideContraction, fw)
            };
            if f(&xc) < limit {
                pts[n] = xc;
                kind
            } else {
                for p in pts.iter_mut().skip(1) {
                    *p = proj(
                        (0..n)
                            .map(|k| s.points[0][k] + 0.5 * (p[k] - s.points[0][k]))
                            .collect(),
                    );
                }
                Step::Shrink
            }
        };
        (kind, pts)
    }

    /// Rosenbrock's valley from (0.5, 0.5) in [0, 1]²: 40 steps take every kind of step,
    /// each the textbook's, to the same vertices.
    #[test]
    fn every_step_is_the_textbook_step() {
        let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let mut s = Simplex::new(&rosenbrock, &[0.5, 0.5], 0.0, 1.0);
        let mut seen = Vec::new();
        for k in 0..40 {
            s.sort();
            let (kind, points) = textbook_step(&s, &rosenbrock);
            let got = s.step(&rosenbrock);
            assert_eq!(got, kind, "step {k}");
            for (p, q) in s.points.iter().zip(&points) {
                for (a, b) in p.iter().zip(q) {
                    assert!(
                        (a - b).abs() <= 1e-15,
                        "step {k} ({kind:?}): {:?} vs {points:?}",
                        s.points
                    );
                }
            }
            assert_eq!(
                s.values,
                s.points.iter().map(|v| rosenbrock(v)).collect::<Vec<_>>()
            );
            seen.push(kind);
        }
        for kind in [
            Step::Reflection,
            Step::Expansion,
            Step::OutsideContraction,
            Step::InsideContraction,
            Step::Shrink,
        ] {
            assert!(seen.contains(&kind), "{kind:?} not taken: {seen:?}");
        }
    }
}
