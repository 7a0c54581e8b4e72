//! N instances stepped in N threads at once give bit-identical results to the same instances
//! run one after the other: no shared state between instances (the NTF design with Clarabel
//! and the static OpenBLAS included).

mod common;

use common::*;
use fmi_export::{Causality, Start};
use fmi_import::{Library, OK};
use std::sync::Barrier;

const N: usize = 4;
const STEPS: u64 = 3000;

/// One instance's whole life: parameters depending on `i`, initialization, STEPS steps; the
/// statuses and output bits.
fn life(kind: Kind, lib: &Library, i: usize, barrier: Option<&Barrier>) -> Vec<u64> {
    let (inst, _) = lib.instantiate(&format!("thread{i}"), kind.guid(), false);
    let inst = inst.unwrap();
    match kind.name() {
        MOTOR => {
            use fmu_motor::md::vr;
            if i % 2 == 1 {
                assert_eq!(inst.set_integer(&[vr::MODEL], &[2]), OK);
            }
            assert_eq!(
                inst.set_real(
                    &[vr::SLIP, vr::J],
                    &[0.05 + 0.1 * i as f64, 0.02 + 0.001 * i as f64]
                ),
                OK
            );
        }
        MODULATOR => {
            use fmu_modulator::md::{ntfdesign, vr};
            // Every thread designs a motor-aware FIR NTF (an SDP) at the same time.
            assert_eq!(
                inst.set_integer(
                    &[vr::NTF_DESIGN, vr::FIR_ORDER, vr::SEED],
                    &[ntfdesign::MOTOR_FIR, 6 + i as i32, i as i32]
                ),
                OK
            );
            assert_eq!(
                inst.set_real(
                    &[vr::DESIGN_SLIP, vr::DITHER],
                    &[0.1 + 0.2 * i as f64, 0.01 * i as f64]
                ),
                OK
            );
        }
        VECTOR => {
            // References, penalty and look-ahead per instance (zero references would leave
            // every instance at the zero vector).
            let vr = |name| kind.vr(name);
            assert_eq!(
                inst.set_real(
                    &[vr("v_a_ref"), vr("v_b_ref"), vr("switching_penalty")],
                    &[100.0 + 10.0 * i as f64, -30.0 * i as f64, 0.01 * i as f64]
                ),
                OK
            );
            assert_eq!(inst.set_integer(&[vr("lookahead")], &[i as i32 % 3]), OK);
        }
        // Any other FMU: its first positive Real parameter, scaled per instance.
        _ => {
            let (vr, x) = kind
                .variables()
                .iter()
                .find_map(|v| match (v.causality, v.start) {
                    (Causality::Parameter, Some(Start::Real(x))) if x > 0.0 => Some((v.vr, x)),
                    _ => None,
                })
                .expect("a positive Real parameter");
            assert_eq!(inst.set_real(&[vr], &[x * (1.0 + 0.1 * i as f64)]), OK);
        }
    }
    if let Some(b) = barrier {
        b.wait();
    }
    let mut out = Vec::new();
    out.push(inst.setup(0.0) as u64);
    out.push(inst.enter_init() as u64);
    out.push(inst.exit_init() as u64);
    if kind == Kind::modulator() {
        out.extend(
            inst.get_real(&kind.real_outputs())
                .unwrap()
                .iter()
                .map(|x| x.to_bits()),
        );
    }
    run_steps(kind, &inst, 0, STEPS, 1.0 + 0.1 * i as f64, &mut out);
    out
}

#[test]
fn instances_in_threads_are_bit_identical_to_sequential_runs() {
    for kind in kinds() {
        let lib = kind.load();
        let sequential: Vec<Vec<u64>> = (0..N).map(|i| life(kind, &lib, i, None)).collect();
        for (i, run) in sequential.iter().enumerate() {
            assert!(
                run.iter().take(3).all(|s| *s == OK as u64),
                "{kind:?} {i}: initialization"
            );
        }
        for round in 0..2 {
            let barrier = Barrier::new(N);
            let parallel: Vec<Vec<u64>> = std::thread::scope(|s| {
                let handles: Vec<_> = (0..N)
                    .map(|i| {
                        let (lib, barrier) = (&lib, &barrier);
                        s.spawn(move || life(kind, lib, i, Some(barrier)))
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for i in 0..N {
                assert!(parallel[i] == sequential[i], "{kind:?} round {round}: instance {i} differs between its thread and the sequential run");
            }
        }
        // Instances are not all alike (the comparison is not trivially true).
        assert_ne!(sequential[0], sequential[1]);
    }
}
