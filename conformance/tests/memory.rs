//! Memory: load, instantiate, use, free and unload each library 100 times in one process;
//! thousands of instances in a row. No crash, and the resident set does not grow with the
//! number of cycles (the load/unload bound not checked under valgrind or qemu-user, whose own
//! memory it would measure: qemu translates each newly loaded library's code again). (scripts/valgrind runs the C-ABI tests under memcheck for invalid accesses and
//! definite leaks.)

mod common;

use common::*;
use fmi_import::{Library, OK};

/// The tests of this file measure the process's memory: one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Resident set size of this process, in kB.
#[cfg(unix)]
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// The working set of this process, in kB (Windows' resident set).
#[cfg(windows)]
fn rss_kb() -> u64 {
    /// `PROCESS_MEMORY_COUNTERS`.
    #[repr(C)]
    #[derive(Default)]
    struct Counters {
        cb: u32,
        page_fault_count: u32,
        peak_working_set_size: usize,
        working_set_size: usize,
        quota: [usize; 4],
        pagefile_usage: usize,
        peak_pagefile_usage: usize,
    }
    #[link(name = "kernel32")]
    extern "system" {
        fn GetCurrentProcess() -> *mut std::ffi::c_void;
        fn K32GetProcessMemoryInfo(p: *mut std::ffi::c_void, c: *mut Counters, cb: u32) -> i32;
    }
    let mut c = Counters {
        cb: std::mem::size_of::<Counters>() as u32,
        ..Default::default()
    };
    // SAFETY: the pseudo-handle of this process and a counters struct of the size given.
    assert_ne!(
        unsafe { K32GetProcessMemoryInfo(GetCurrentProcess(), &mut c, c.cb) },
        0
    );
    c.working_set_size as u64 / 1024
}

/// A short life of one instance, touching every kind of allocation: strings, FMU states,
/// serialization, the design.
fn use_once(kind: Kind, lib: &Library) {
    let (inst, log) = lib.instantiate("cycle", kind.guid(), true);
    let inst = inst.unwrap();
    inst.initialize();
    let mut out = Vec::new();
    run_steps(kind, &inst, 0, 10, 1.0, &mut out);
    let s = inst.get_state().unwrap();
    let bytes = inst.serialize(&s).unwrap();
    let s2 = inst.deserialize(&bytes).unwrap();
    assert_eq!(inst.set_state(&s2), OK);
    assert_eq!(inst.free_state(s), OK);
    assert_eq!(inst.free_state(s2), OK);
    if kind == Kind::modulator() {
        assert!(!inst.get_string(&[fmu_modulator::md::vr::NTF]).unwrap()[0].is_empty());
    }
    assert_eq!(inst.terminate(), OK);
    assert!(!log.lock().unwrap().is_empty());
}

fn cycles() -> usize {
    if under_valgrind() {
        env_usize("CONFORMANCE_CYCLES", 3)
    } else {
        env_usize("CONFORMANCE_CYCLES", 100)
    }
}

#[test]
fn load_instantiate_free_unload_100_times() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for kind in kinds() {
        let path = fmi_import::release_library(kind.crate_name());
        let n = cycles();
        let mut rss = Vec::new();
        for _ in 0..n {
            let lib = Library::load(&path).unwrap();
            use_once(kind, &lib);
            drop(lib); // dlclose
            rss.push(rss_kb());
        }
        // Growth over the second half of the cycles (the first ones warm up allocators).
        let growth = rss[n - 1] as i64 - rss[n / 2] as i64;
        println!(
            "{kind:?}: {n} load/unload cycles, RSS {} kB -> {} kB -> {} kB",
            rss[0],
            rss[n / 2],
            rss[n - 1]
        );
        if !under_valgrind() && !under_qemu() {
            assert!(
                growth < 4096,
                "{kind:?}: RSS grew by {growth} kB over the last {} load/unload cycles",
                n - n / 2
            );
        }
    }
}

#[test]
fn thousands_of_instances_do_not_accumulate_memory() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for kind in kinds() {
        let lib = kind.load();
        let n = if under_valgrind() { 20 } else { 4000 };
        let mut rss = Vec::new();
        for _ in 0..n {
            use_once(kind, &lib);
            rss.push(rss_kb());
        }
        let growth = rss[n - 1] as i64 - rss[n / 2] as i64;
        println!(
            "{kind:?}: {n} instances, RSS {} kB -> {} kB -> {} kB",
            rss[0],
            rss[n / 2],
            rss[n - 1]
        );
        if !under_valgrind() {
            assert!(
                growth < 2048,
                "{kind:?}: RSS grew by {growth} kB over the last {} instances",
                n - n / 2
            );
        }
    }
}
