//! A bounded fuzz harness for the FMUs' state deserialisation (the one place an FMU reads bytes it did not
//! write). Two layers are held apart:
//!
//! - **Integrity**: every single-bit flip of every byte, every truncation, extensions, and every swap of a
//!   genuine state between FMU kinds, FMI versions and interfaces is refused, with the instance untouched:
//!   no corrupt blob is accepted.
//! - **Validation behind the checksum**: crafted states with a valid checksum (hostile values written
//!   into fields, then the checksum recomputed, as someone editing a blob would) are either refused or
//!   restore a state that steps and reads without a panic and without a non-finite output under an OK
//!   status; the crafted states an adversarial review found accepted are refused by name.
//!
//! Deterministic (a fixed-seed generator), so every run replays the same cases.

use hawkmoth::checksum::fnv1a;
use hawkmoth_fmu::instance::{ExchangeCall, Instance, Status};
use hawkmoth_fmu::variables::{Causality, ModelKind, Type, Vr, VR_FEEDBACK, VR_TRIM};

/// xorshift64*: deterministic, dependency-free.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const SEED: u64 = 0x5eed_f00d_cafe_d00d;
/// Each plausible crafted blob rebuilds the FMU's model (trim and servo design), tens of milliseconds.
const CRAFTED_PER_FMU: usize = 80;
const HOSTILE: [f64; 10] =
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 1.8446744073709552e19, -1.0, 0.0, 4.0, 1e15];
/// Bytes before the time in a serialised state (tag, kind, version, interface, phase, flag, fingerprint).
const HEADER: usize = 21;
const H: f64 = 1.0 / 3000.0;

/// Which FMU, FMI version and interface.
#[derive(Debug, Clone, Copy)]
struct Flavour {
    kind: ModelKind,
    fmi: u8,
    exchange: bool,
}

fn flavours() -> Vec<Flavour> {
    let mut v = Vec::new();
    for kind in ModelKind::ALL {
        for fmi in [2, 3] {
            v.push(Flavour { kind, fmi, exchange: false });
            if matches!(kind, ModelKind::Plant | ModelKind::DrivenPlant) {
                v.push(Flavour { kind, fmi, exchange: true });
            }
        }
    }
    v
}

/// An initialised instance that has run a little: 40 grid steps in co-simulation, or in continuous-time
/// mode with its states set in model exchange. `setup` sets parameters before initialisation.
fn started_with(f: Flavour, setup: impl Fn(&mut Instance)) -> Instance {
    let mut i = Instance::new(f.kind, "fuzz", Box::new(|_, _, _| {}));
    i.exchange = f.exchange;
    i.fmi_version = f.fmi;
    assert_eq!(i.setup(0.0), Status::Ok);
    setup(&mut i);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok, "{f:?}");
    if f.exchange {
        assert_eq!(i.exchange_call("EnterContinuousTimeMode", ExchangeCall::EnterContinuousTimeMode), Status::Ok);
        let mut x = vec![0.0; hawkmoth_fmu::variables::continuous_states(f.kind).len()];
        assert_eq!(i.get_states(&mut x), Status::Ok);
        x[0] += 0.01;
        assert_eq!(i.set_time(0.01), Status::Ok);
        assert_eq!(i.set_states(&x), Status::Ok);
    } else {
        for k in 0..40 {
            assert_eq!(i.do_step(k as f64 * H, H), Status::Ok);
        }
    }
    i
}

fn started(f: Flavour) -> Instance {
    started_with(f, |_| {})
}

fn outputs(kind: ModelKind) -> Vec<Vr> {
    kind.variables().iter().filter(|v| v.causality == Causality::Output).map(|v| v.vr).collect()
}

fn read(i: &mut Instance, outs: &[Vr]) -> Vec<u64> {
    outs.iter().map(|&vr| i.get(vr, Type::Real).unwrap().to_bits()).collect()
}

/// Recomputes the checksum of an edited blob (what a deliberate edit would do).
fn reseal(b: &mut [u8]) {
    let n = b.len() - 8;
    let sum = fnv1a(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
}

#[test]
fn no_flipped_truncated_extended_or_swapped_fmu_state_is_accepted() {
    let fl = flavours();
    let blobs: Vec<(Flavour, Vec<u8>)> = fl
        .iter()
        .map(|&f| {
            let i = started(f);
            (f, i.serialize(&i.snapshot()))
        })
        .collect();
    let mut cases = 0;
    for (f, blob) in &blobs {
        let mut inst = started(*f);
        let outs = outputs(f.kind);
        let reference = read(&mut inst, &outs);
        // The genuine blob restores.
        assert!(inst.deserialize(blob).is_ok(), "{f:?}: its own state refused");
        let mut refuse = |b: &[u8], what: &str| {
            cases += 1;
            assert!(inst.deserialize(b).is_err(), "{f:?}: {what} accepted");
        };
        for at in 0..blob.len() {
            for bit in 0..8 {
                let mut b = blob.clone();
                b[at] ^= 1 << bit;
                refuse(&b, &format!("bit {bit} of byte {at} flipped"));
            }
        }
        for len in 0..blob.len() {
            refuse(&blob[..len], &format!("truncated to {len} bytes"));
        }
        for extra in 1..=16 {
            let mut b = blob.clone();
            b.extend(std::iter::repeat_n(0u8, extra));
            refuse(&b, &format!("extended by {extra} zero bytes"));
        }
        for (g, other) in &blobs {
            if (g.kind, g.fmi, g.exchange) != (f.kind, f.fmi, f.exchange) {
                refuse(other, &format!("state of {g:?}"));
            }
        }
        assert_eq!(read(&mut inst, &outs), reference, "{f:?}: a refusal changed the instance");
    }
    println!("{cases} corrupt FMU states, all refused");
}

#[test]
fn crafted_states_with_a_valid_checksum_are_refused_or_restore_something_that_steps() {
    let mut rng = Rng(SEED);
    let (mut refused, mut restored) = (0, 0);
    for f in flavours().into_iter().filter(|f| f.fmi == 2) {
        let mut inst = started(f);
        let blob = inst.serialize(&inst.snapshot());
        let outs = outputs(f.kind);
        let reference = read(&mut inst, &outs);
        let mut probe = started(f);
        for _ in 0..CRAFTED_PER_FMU {
            let mut b = blob.clone();
            match rng.below(3) {
                0 => {
                    let at = rng.below(b.len() - 8);
                    b[at] ^= 1 << rng.below(8);
                }
                1 => {
                    let slot = HEADER + 8 * rng.below((b.len() - HEADER - 8) / 8);
                    b[slot..slot + 8].copy_from_slice(&HOSTILE[rng.below(HOSTILE.len())].to_le_bytes());
                }
                _ => b[11 + rng.below(2)] = rng.next() as u8,
            }
            reseal(&mut b);
            match inst.deserialize(&b) {
                Err(_) => {
                    refused += 1;
                    assert_eq!(read(&mut inst, &outs), reference, "{f:?}: a refusal changed the instance");
                }
                Ok(snap) => {
                    restored += 1;
                    if probe.restore(&snap) != Status::Ok {
                        continue;
                    }
                    let t = probe.time();
                    if f.exchange || probe.do_step(t, H) == Status::Ok {
                        for &vr in &outs {
                            if let Ok(v) = probe.get(vr, Type::Real) {
                                assert!(v.is_finite(), "{f:?}: output {vr} is {v} with status OK");
                            }
                        }
                    }
                }
            }
        }
    }
    println!("{refused} crafted states refused, {restored} restored and stepped");
    assert!(refused > 0 && restored > 0);
}

/// The crafted states an adversarial review found accepted, each refused by name.
#[test]
fn the_crafted_states_found_accepted_are_refused() {
    let f64_at = |b: &mut [u8], at: usize, v: f64| b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    let slots = |kind: ModelKind| kind.variables().iter().map(|v| v.vr.slot() + 1).max().unwrap();
    let cs = |kind| Flavour { kind, fmi: 2, exchange: false };
    let check = |f: Flavour, setup: &dyn Fn(&mut Instance), edit: &dyn Fn(&mut Vec<u8>), what: &str| {
        let mut inst = started_with(f, setup);
        let mut b = inst.serialize(&inst.snapshot());
        edit(&mut b);
        reseal(&mut b);
        let r = inst.deserialize(&b);
        assert!(r.is_err(), "{f:?}: {what} accepted");
        println!("{what}: {}", r.unwrap_err());
    };
    let none = |_: &mut Instance| {};
    // The start of the dynamic state: after the time, the values and the dynamic length.
    let dynamic = |kind| HEADER + 8 * (2 + slots(kind));
    check(cs(ModelKind::Plant), &none, &|b| b[12] = 0, "no model in step mode");
    check(cs(ModelKind::Plant), &none, &|b| b[12] = 0xAB, "model flag 0xAB");
    check(cs(ModelKind::Plant), &none, &|b| b[11] = 0xEE, "instance state 0xEE");
    check(cs(ModelKind::Plant), &none, &|b| f64_at(b, HEADER, 1e12), "saved time 1e12 s");
    check(cs(ModelKind::Controller), &none, &|b| f64_at(b, dynamic(ModelKind::Controller), f64::NAN), "NaN integrator");
    let beat_map = |i: &mut Instance| {
        assert_eq!(i.set(VR_TRIM, 2.0, Type::Integer), Status::Ok);
        assert_eq!(i.set(VR_FEEDBACK, 3.0, Type::Integer), Status::Ok);
    };
    // The beat-map memory: 3 integrators, the sum (4), the held command (3), the flag, since, next.
    check(
        cs(ModelKind::Controller),
        &beat_map,
        &|b| f64_at(b, dynamic(ModelKind::Controller) + 8 * 12, 1e300),
        "update counter 1e300",
    );
    // A model-exchange state into a co-simulation instance of the same FMU, and FMI 2 into FMI 3.
    let me = started(Flavour { kind: ModelKind::Plant, fmi: 2, exchange: true });
    let me_blob = me.serialize(&me.snapshot());
    assert!(started(cs(ModelKind::Plant)).deserialize(&me_blob).is_err());
    let cs2 = started(cs(ModelKind::Plant));
    let cs2_blob = cs2.serialize(&cs2.snapshot());
    assert!(started(Flavour { kind: ModelKind::Plant, fmi: 3, exchange: false }).deserialize(&cs2_blob).is_err());
}
