//! The VectorDeltaSigmaModulator through its C ABI, loaded from the release `.so` with dlopen,
//! against closed forms written out here independently of `deltasigma::vector`: the eight
//! switching states as leg voltages ±V, their αβ vectors by the Clarke transform, the
//! hexagon integrator x ← x + u − V(x) with its nearest-vector rule, and the loop identity
//! V = U + NTF·E (so that y = V − E must quantize to V).

use fmi_import::{logged, Instance, Library, ERROR, OK, WARNING};
use fmu_vector::md::{ntfdesign, vr, GUID, INSTANTIATION_TOKEN};
use std::f64::consts::PI;

const V: f64 = 320.0;
const FS: f64 = 100_000.0;
const LEVELS: [u32; 3] = [vr::V_A, vr::V_B, vr::V_C];
const AVERAGES: [u32; 3] = [vr::V_A_AVG, vr::V_B_AVG, vr::V_C_AVG];
const REFERENCES: [u32; 3] = [vr::V_A_REF, vr::V_B_REF, vr::V_C_REF];

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_vector")).unwrap()
}

/// An instance with `reals`/`integers` set before initialization, initialized at t = 0.
fn vector<'a>(lib: &'a Library, reals: &[(u32, f64)], integers: &[(u32, i32)]) -> Instance<'a> {
    let (inst, log) = lib.instantiate("vector", GUID, false);
    let inst = inst.unwrap();
    for &(r, x) in reals {
        assert_eq!(inst.set_real(&[r], &[x]), OK);
    }
    for &(r, x) in integers {
        assert_eq!(inst.set_integer(&[r], &[x]), OK);
    }
    assert_eq!(inst.setup(0.0), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK, "{:?}", fmi_import::messages(&log));
    inst
}

/// (α, β) of three leg values, amplitude-invariant: α = (2a − b − c)/3, β = (b − c)/√3.
fn alpha_beta(x: [f64; 3]) -> (f64, f64) {
    (
        (2.0 * x[0] - x[1] - x[2]) / 3.0,
        (x[1] - x[2]) / 3f64.sqrt(),
    )
}

/// The αβ vector of state s (bit k = leg k at +1, else −1), in units of V.
fn state_vector(s: i32) -> (f64, f64) {
    alpha_beta([0, 1, 2].map(|k| if s >> k & 1 == 1 { 1.0 } else { -1.0 }))
}

/// The nearest of the 7 vectors to w (the zero vector as the zero state one transition from
/// `prev` or fewer, which on a tie wins: it comes first).
fn nearest(w: (f64, f64), prev: i32) -> i32 {
    let zero = if (prev & 7).count_ones() <= 1 { 0 } else { 7 };
    let mut best = (f64::INFINITY, zero);
    for s in [zero, 1, 2, 3, 4, 5, 6] {
        let v = state_vector(s);
        let d = (w.0 - v.0).powi(2) + (w.1 - v.1).powi(2);
        if d < best.0 {
            best = (d, s);
        }
    }
    best.1
}

fn levels(inst: &Instance) -> [f64; 3] {
    inst.get_real(&LEVELS).unwrap().try_into().unwrap()
}

fn state(inst: &Instance) -> i32 {
    inst.get_integer(&[vr::STATE]).unwrap()[0]
}

/// A deterministic sequence of references inside the hexagon's inscribed circle (V).
fn references(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut x = seed;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (r, th) = (1.1 * V * next().sqrt(), 2.0 * PI * next());
            [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0].map(|p| r * (th + p).cos() + 40.0)
        })
        .collect()
}

/// The leg voltages are the state's; u = V₁/3 (v_a_ref = 2V/3) gives the period 000, 100,
/// 000, whose differential averages over each 3-tick step are the reference's exactly.
#[test]
fn a_constant_reference_is_the_average_of_its_period() {
    let lib = library();
    let inst = vector(&lib, &[(vr::V_A_REF, 2.0 * V / 3.0)], &[]);
    // before the first tick: the nearest vector to u = 4/9 along α is zero, 000
    assert_eq!((state(&inst), levels(&inst)), (0, [-V, -V, -V]));
    let mut seen = Vec::new();
    for k in 0..300 {
        assert_eq!(inst.do_step(k as f64 * 3.0 / FS, 3.0 / FS), OK);
        let avg = inst.get_real(&AVERAGES).unwrap();
        let cm = inst.real(vr::V_CM_AVG);
        assert!((cm - avg.iter().sum::<f64>() / 3.0).abs() < 1e-12 * V);
        let diff = [avg[0] - cm, avg[1] - cm, avg[2] - cm];
        // the reference's differential part: (2V/3)·(2/3, −1/3, −1/3)
        let want = [4.0 * V / 9.0, -2.0 * V / 9.0, -2.0 * V / 9.0];
        for leg in 0..3 {
            assert!(
                (diff[leg] - want[leg]).abs() < 1e-12 * V,
                "step {k}: {diff:?}"
            );
        }
        seen.push(state(&inst));
        let s = state(&inst);
        let l = levels(&inst);
        for (leg, x) in l.iter().enumerate() {
            assert_eq!(*x, if s >> leg & 1 == 1 { V } else { -V });
        }
    }
    assert!(seen.iter().all(|&s| s == 0), "{seen:?}");
    // one active vector per period: leg a up and down again, the others never
    let counts = inst
        .get_integer(&[
            vr::SWITCH_COUNT,
            vr::SWITCH_COUNT_A,
            vr::SWITCH_COUNT_B,
            vr::SWITCH_COUNT_C,
        ])
        .unwrap();
    assert_eq!(counts, [600, 600, 0, 0]);
    assert!((inst.real(vr::SWITCHING_RATE) - 600.0 / 3.0 / 9e-3).abs() < 1e-6);
}

/// Order 1 (the defaults: DELSIG order 1, h_inf = 2) is the hexagon integrator
/// x ← x + u − V, V the nearest vector to x + u, written out here.
#[test]
fn order_one_is_the_hexagon_integrator() {
    let lib = library();
    let inst = vector(&lib, &[], &[]);
    assert_eq!(
        inst.get_string(&[vr::NTF]).unwrap()[0]
            .split("\"zeros\"")
            .next()
            .unwrap(),
        "{\"b\":[1.0,-1.0],\"a\":[1.0],"
    );
    let (mut x, mut prev) = ((0.0, 0.0), 0);
    for (k, u) in references(20_000, 5).into_iter().enumerate() {
        assert_eq!(inst.set_real(&REFERENCES, &u), OK);
        assert_eq!(inst.do_step(k as f64 / FS, 1.0 / FS), OK);
        let (ua, ub) = alpha_beta(u.map(|v| v / V));
        let w = (x.0 + ua, x.1 + ub);
        let s = nearest(w, prev);
        let v = state_vector(s);
        x = (w.0 - v.0, w.1 - v.1);
        prev = s;
        assert_eq!(state(&inst), s, "tick {k}");
    }
    assert!(!inst.get_boolean(&[vr::OVERLOAD]).unwrap()[0]);
}

/// V = U + NTF·E for a second-order DELSIG NTF: E recovered from V − U by the inverse filter
/// A/B, y = V − E must be nearer to V than to any other vector (the quantizer's choice).
#[test]
fn the_vectors_are_the_reference_plus_the_shaped_error() {
    let lib = library();
    let inst = vector(
        &lib,
        &[(vr::H_INF, 1.5)],
        &[
            (vr::ORDER, 2),
            (vr::OPT, 0),
            (vr::NTF_DESIGN, ntfdesign::DELSIG),
        ],
    );
    let ntf = inst.get_string(&[vr::NTF]).unwrap()[0].clone();
    let coeffs = |key: &str| -> Vec<f64> {
        let s = &ntf[ntf.find(&format!("\"{key}\":[")).unwrap() + key.len() + 4..];
        s[..s.find(']').unwrap()]
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let (b, a) = (coeffs("b"), coeffs("a"));
    assert_eq!(b.len(), 3);
    let n = 4000;
    let (mut w, mut e) = (vec![(0.0, 0.0); n], vec![(0.0, 0.0); n]);
    for (k, u) in references(n, 11)
        .into_iter()
        .map(|u| u.map(|x| 0.5 * x))
        .enumerate()
    {
        assert_eq!(inst.set_real(&REFERENCES, &u), OK);
        assert_eq!(inst.do_step(k as f64 / FS, 1.0 / FS), OK);
        let s = state(&inst);
        let (va, vb) = state_vector(s);
        let (ua, ub) = alpha_beta(u.map(|v| v / V));
        w[k] = (va - ua, vb - ub);
        // B·e = A·w, b[0] = 1
        let mut acc = w[k];
        for j in 1..b.len().max(a.len()) {
            if j <= k {
                let (aj, bj) = (
                    a.get(j).copied().unwrap_or(0.0),
                    b.get(j).copied().unwrap_or(0.0),
                );
                acc.0 += aj * w[k - j].0 - bj * e[k - j].0;
                acc.1 += aj * w[k - j].1 - bj * e[k - j].1;
            }
        }
        e[k] = acc;
        let y = (va - acc.0, vb - acc.1);
        // the chosen vector is a nearest one to y (up to rounding of exact ties)
        let dist = |s: i32| {
            let v = state_vector(s);
            (y.0 - v.0).powi(2) + (y.1 - v.1).powi(2)
        };
        let best = (0..8).map(dist).fold(f64::INFINITY, f64::min);
        assert!(dist(s) <= best + 1e-9, "tick {k}: state {s}");
    }
}

/// A common value added to the three references (SVPWM's min–max zero sequence here) changes
/// nothing: the states are the same, tick for tick (with dyadic values and v_full_scale = 256
/// every transform is exact, so not even a rounding differs).
#[test]
fn the_references_zero_sequence_has_no_effect() {
    let lib = library();
    let params = [(vr::V_FULL_SCALE, 256.0), (vr::H_INF, 1.5)];
    let plain = vector(&lib, &params, &[(vr::ORDER, 3)]);
    let shifted = vector(&lib, &params, &[(vr::ORDER, 3)]);
    let dyadic = |x: f64| (x * 64.0).round() / 64.0;
    for k in 0..20_000 {
        let th = 2.0 * PI * 50.0 * k as f64 / FS;
        let u = [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0].map(|p| dyadic(150.0 * (th + p).cos()));
        let z = -(u.iter().cloned().fold(f64::MIN, f64::max)
            + u.iter().cloned().fold(f64::MAX, f64::min))
            / 2.0;
        let t = k as f64 / FS;
        assert_eq!(plain.set_real(&REFERENCES, &u), OK);
        assert_eq!(shifted.set_real(&REFERENCES, &u.map(|x| x + z)), OK);
        assert_eq!(
            (plain.do_step(t, 1.0 / FS), shifted.do_step(t, 1.0 / FS)),
            (OK, OK)
        );
        assert_eq!(state(&plain), state(&shifted), "tick {k}");
    }
}

/// Each parameter outside its domain is refused at initialization naming it; a tunable one
/// set between steps is refused naming it and the old value stays in force.
#[test]
fn bad_parameters_are_refused_naming_them() {
    let lib = library();
    type Set = Box<dyn Fn(&Instance) -> i32>;
    let cases: Vec<(&str, Set)> = vec![
        (
            "switching_penalty",
            Box::new(|i| i.set_real(&[vr::SWITCHING_PENALTY], &[-0.1])),
        ),
        (
            "switching_penalty",
            Box::new(|i| i.set_real(&[vr::SWITCHING_PENALTY], &[f64::INFINITY])),
        ),
        (
            "lookahead",
            Box::new(|i| i.set_integer(&[vr::LOOKAHEAD], &[5])),
        ),
        (
            "lookahead",
            Box::new(|i| i.set_integer(&[vr::LOOKAHEAD], &[-1])),
        ),
        (
            "v_full_scale",
            Box::new(|i| i.set_real(&[vr::V_FULL_SCALE], &[0.0])),
        ),
        ("fs", Box::new(|i| i.set_real(&[vr::FS], &[0.0]))),
        (
            "eval_frequency",
            Box::new(|i| i.set_real(&[vr::EVAL_FREQUENCY], &[6e4])),
        ),
        (
            "ntf_design",
            Box::new(|i| i.set_integer(&[vr::NTF_DESIGN], &[4])),
        ),
        (
            "design_slip",
            Box::new(|i| i.set_real(&[vr::DESIGN_SLIP], &[0.0])),
        ),
        (
            "ntf_custom",
            Box::new(|i| {
                i.set_integer(&[vr::NTF_DESIGN], &[ntfdesign::CUSTOM]);
                i.set_string(&[vr::NTF_CUSTOM], &["{\"b\": [1, -1], \"a\": [1, -1.5]}"])
            }),
        ),
    ];
    for (name, set) in cases {
        let (inst, log) = lib.instantiate("vector", GUID, true);
        let inst = inst.unwrap();
        // a value out of a declared min/max may already be refused by the set itself
        let status = set(&inst);
        let refused = status == ERROR || {
            assert_eq!((inst.setup(0.0), inst.enter_init()), (OK, OK));
            inst.exit_init() == ERROR
        };
        assert!(refused, "{name}");
        assert!(
            logged(&log, ERROR, name),
            "{name}: {:?}",
            fmi_import::messages(&log)
        );
    }
    let (inst, log) = lib.instantiate("vector", GUID, true);
    let inst = inst.unwrap();
    inst.initialize();
    assert_eq!(inst.set_real(&[vr::SWITCHING_PENALTY], &[f64::NAN]), ERROR);
    assert!(logged(&log, ERROR, "switching_penalty"));
    assert_eq!(inst.real(vr::SWITCHING_PENALTY), 0.0);
    assert_eq!(inst.do_step(0.0, 1e-3), OK);
}

/// A reference far outside the hexagon overloads the loop: warned once (that step returns
/// fmi2Warning), the loop reset, the legs still valid states and the output finite.
#[test]
fn an_overload_is_warned_once_and_recovered() {
    let lib = library();
    let (inst, log) = lib.instantiate("vector", GUID, true);
    let inst = inst.unwrap();
    assert_eq!(inst.set_real(&[vr::V_A_REF], &[3.0 * V]), OK);
    inst.initialize();
    let statuses: Vec<i32> = (0..50)
        .map(|k| inst.do_step(k as f64 * 1e-4, 1e-4))
        .collect();
    assert_eq!(statuses[0], WARNING);
    assert!(statuses[1..].iter().all(|&s| s == OK), "{statuses:?}");
    assert!(inst.get_boolean(&[vr::OVERLOAD]).unwrap()[0]);
    let warnings = fmi_import::messages(&log)
        .iter()
        .filter(|m| m.contains("overload at t ="))
        .count();
    assert_eq!(warnings, 1);
    let y = inst.real(vr::Y_PEAK);
    assert!(y.is_finite() && inst.real(vr::STABILITY_MARGIN) <= 0.0);
    // bound = (4/3)·‖1 − z⁻¹‖₁ = 8/3
    assert!(logged(&log, WARNING, "stability bound 2.667"));
    assert!(levels(&inst).iter().all(|x| x.abs() == V));
}

/// The switching penalty tuned between steps lowers the switching rate from the next tick,
/// and a look-ahead of 2 chooses other states and keeps the averages on the reference (order
/// 2: for the hexagon integrator at λ = 0 the look-ahead's choice is the nearest vector's).
#[test]
fn penalty_and_lookahead_trade_switching() {
    let lib = library();
    let run = |lambda: f64, d: i32, tune_to: Option<f64>| {
        let inst = vector(
            &lib,
            &[(vr::SWITCHING_PENALTY, lambda), (vr::H_INF, 1.5)],
            &[(vr::LOOKAHEAD, d), (vr::ORDER, 2)],
        );
        let (mut diff_err, mut states): (f64, Vec<i32>) = (0.0, Vec::new());
        for k in 0..2000 {
            if k == 1000 {
                if let Some(l) = tune_to {
                    assert_eq!(inst.set_real(&[vr::SWITCHING_PENALTY], &[l]), OK);
                }
            }
            let t = k as f64 * 1e-4;
            let u = [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0]
                .map(|p| 192.0 * (2.0 * PI * 50.0 * (t + 5e-5) + p).cos());
            assert_eq!(inst.set_real(&REFERENCES, &u), OK);
            assert_eq!(inst.do_step(t, 1e-4), OK);
            let avg = inst.get_real(&AVERAGES).unwrap();
            let cm = inst.real(vr::V_CM_AVG);
            diff_err = diff_err.max((avg[0] - cm - u[0]).abs());
            states.push(state(&inst));
        }
        (inst.real(vr::SWITCHING_RATE), diff_err, states)
    };
    let (plain, e0, greedy) = run(0.0, 0, None);
    let (penalized, ..) = run(0.3, 0, None);
    let (tuned, ..) = run(0.0, 0, Some(0.3));
    let (_, e2, ahead) = run(0.0, 2, None);
    assert!(penalized < 0.8 * plain, "{penalized} {plain}");
    assert!(tuned < plain && tuned > penalized, "{tuned}");
    // 10 ticks per step: the averages follow the sine within a few active vectors' volt-seconds
    for e in [e0, e2] {
        assert!(e < 0.35 * 4.0 / 3.0 * V, "{e}");
    }
    let differ = greedy.iter().zip(&ahead).filter(|(a, b)| a != b).count();
    assert!(differ > 100, "{differ}");
}

/// FMI 3.0 block steps of N ticks against one tick per step: the same levels, bit for bit.
#[test]
fn block_steps_equal_one_tick_steps_bit_for_bit() {
    use fmi_import::fmi3::Library as Library3;
    let lib = Library3::load(&fmi_import::release_library("fmu_vector")).unwrap();
    let start = |blocks: Option<u64>| {
        let (inst, _) = lib.instantiate("vector", INSTANTIATION_TOKEN, false);
        let inst = inst.unwrap();
        if let Some(n) = blocks {
            assert_eq!(inst.enter_configuration_mode(), OK);
            assert_eq!(inst.set_uint64(&[vr::SAMPLES_PER_STEP], &[n]), OK);
            assert_eq!(inst.exit_configuration_mode(), OK);
        }
        assert_eq!(inst.set_integer(&[vr::ORDER, vr::LOOKAHEAD], &[2, 1]), OK);
        assert_eq!(
            inst.set_real(&[vr::H_INF, vr::SWITCHING_PENALTY], &[1.5, 0.02]),
            OK
        );
        assert_eq!(inst.setup(0.0), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), OK);
        inst
    };
    let n = 500;
    let (block, fine) = (start(Some(n as u64)), start(None));
    let u = references(20 * n, 3);
    let blocks = [vr::V_A_REF_BLOCK, vr::V_B_REF_BLOCK, vr::V_C_REF_BLOCK];
    let outs = [vr::V_A_BLOCK, vr::V_B_BLOCK, vr::V_C_BLOCK];
    for i in 0..20 {
        let chunk = &u[i * n..(i + 1) * n];
        let refs: Vec<f64> = (0..3)
            .flat_map(|k| chunk.iter().map(move |x| x[k]))
            .collect();
        assert_eq!(block.set_float64s(&blocks, &refs), OK);
        assert_eq!(block.do_step(i as f64 * n as f64 / FS, n as f64 / FS), OK);
        let got = block.get_float64s(&outs, 3 * n).unwrap();
        for (j, x) in chunk.iter().enumerate() {
            let k = i * n + j;
            assert_eq!(fine.set_real(&REFERENCES, x), OK);
            assert_eq!(fine.do_step(k as f64 / FS, 1.0 / FS), OK);
            let want = fine.get_real(&LEVELS).unwrap();
            assert_eq!([got[j], got[n + j], got[2 * n + j]], want[..], "tick {k}");
        }
        let (b, f) = (
            block.get_integer(&[vr::SWITCH_COUNT, vr::STATE]).unwrap(),
            fine.get_integer(&[vr::SWITCH_COUNT, vr::STATE]).unwrap(),
        );
        assert_eq!(b, f);
        assert_eq!(block.get_real(&[vr::Y_PEAK]), fine.get_real(&[vr::Y_PEAK]));
    }
}

/// The switching rates of the period 000, 100, 000 (u = V₁/3): per leg, the transitions of the
/// three legs / 3 per second; the recent one over the last round(fs/eval_frequency) = 2000
/// ticks (all ticks while fewer have run), both counted here from the period itself; 0 before
/// any time has passed. And eval_frequency must stay below fs/2.
#[test]
fn the_switching_rates_count_the_transitions_of_the_period() {
    let lib = library();
    let inst = vector(&lib, &[(vr::V_A_REF, 2.0 * V / 3.0)], &[]);
    assert_eq!(inst.real(vr::SWITCHING_RATE), 0.0);
    // leg a changes at every tick k ≥ 1 with k mod 3 ≠ 0
    let changes = |from: u64, to: u64| (from.max(1)..to).filter(|k| k % 3 != 0).count() as f64;
    for (steps, window_from) in [(300u64, 0u64), (1000, 1000)] {
        let inst = vector(&lib, &[(vr::V_A_REF, 2.0 * V / 3.0)], &[]);
        for k in 0..steps {
            assert_eq!(inst.do_step(k as f64 * 3.0 / FS, 3.0 / FS), OK);
        }
        let ticks = 3 * steps;
        let seconds = ticks as f64 / FS;
        let rate = inst.real(vr::SWITCHING_RATE);
        assert!(
            (rate - changes(0, ticks) / 3.0 / seconds).abs() < 1e-9 * rate,
            "{rate}"
        );
        let recent = inst.real(vr::SWITCHING_RATE_RECENT);
        let span = (ticks - window_from) as f64 / FS;
        let want = changes(window_from, ticks) / 3.0 / span;
        assert!(
            (recent - want).abs() < 1e-9 * want,
            "{steps} steps: {recent} vs {want}"
        );
    }
    let (inst, log) = lib.instantiate("vector", GUID, true);
    let inst = inst.unwrap();
    assert_eq!(inst.set_real(&[vr::EVAL_FREQUENCY], &[FS / 2.0]), OK);
    assert_eq!((inst.setup(0.0), inst.enter_init()), (OK, OK));
    assert_eq!(inst.exit_init(), ERROR);
    assert!(logged(&log, ERROR, "eval_frequency: must be in [0, fs/2)"));
}
