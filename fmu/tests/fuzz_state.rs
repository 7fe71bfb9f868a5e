//! A bounded fuzz harness for the FMUs' state deserialisation (the one place an FMU reads bytes it did not
//! write): mutations of genuine serialised states of every FMU — bytes flipped, 8-byte fields overwritten
//! with hostile values (NaN, ±inf, 1e308, 2⁶⁴ − 1, −1, huge counts), truncated or extended — are either
//! refused, leaving the instance untouched, or restore a state that steps and reads without a panic and
//! without a non-finite output under an OK status. Deterministic (a fixed-seed generator), so every run
//! replays the same cases; the seed and case count are the corpus.

use hawkmoth_fmu::instance::{Instance, Status};
use hawkmoth_fmu::variables::{Causality, ModelKind, Type, Vr};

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
/// Each accepted or plausible blob rebuilds the FMU's model (trim and servo design), tens of milliseconds.
const CASES_PER_FMU: usize = 120;
const HOSTILE: [f64; 10] =
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 1.8446744073709552e19, -1.0, 0.0, 4.0, 1e15];

fn started(kind: ModelKind) -> Instance {
    let mut i = Instance::new(kind, "fuzz", Box::new(|_, _, _| {}));
    assert_eq!(i.setup(0.0), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok, "{kind:?}");
    let h = 1.0 / 3000.0;
    for k in 0..40 {
        assert_eq!(i.do_step(k as f64 * h, h), Status::Ok);
    }
    i
}

fn outputs(kind: ModelKind) -> Vec<Vr> {
    kind.variables().iter().filter(|v| v.causality == Causality::Output).map(|v| v.vr).collect()
}

#[test]
fn mutated_fmu_states_are_refused_or_restore_something_that_steps() {
    let mut rng = Rng(SEED);
    let (mut refused, mut restored) = (0, 0);
    for kind in ModelKind::ALL {
        let mut inst = started(kind);
        let blob = inst.serialize(&inst.snapshot());
        let outs = outputs(kind);
        let reference: Vec<f64> = outs.iter().map(|&vr| inst.get(vr, Type::Real).unwrap()).collect();
        let mut probe = started(kind);
        for _ in 0..CASES_PER_FMU {
            let mut b = blob.clone();
            match rng.below(4) {
                0 => {
                    for _ in 0..1 + rng.below(4) {
                        let at = rng.below(b.len());
                        b[at] ^= 1 << rng.below(8);
                    }
                }
                1 => {
                    let slot = 11 + 8 * rng.below((b.len() - 11) / 8);
                    b[slot..slot + 8].copy_from_slice(&HOSTILE[rng.below(HOSTILE.len())].to_le_bytes());
                }
                2 => b.truncate(rng.below(b.len())),
                _ => b.extend((0..8 * (1 + rng.below(4))).map(|_| rng.next() as u8)),
            }
            match inst.deserialize(&b) {
                Err(_) => {
                    refused += 1;
                    // Refused: the instance is as it was.
                    let now: Vec<f64> = outs.iter().map(|&vr| inst.get(vr, Type::Real).unwrap()).collect();
                    assert_eq!(
                        now.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        reference.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                    );
                }
                Ok(snap) => {
                    restored += 1;
                    if probe.restore(&snap) != Status::Ok {
                        continue;
                    }
                    let t = probe.time();
                    if probe.do_step(t, 1.0 / 3000.0) == Status::Ok {
                        for &vr in &outs {
                            if let Ok(v) = probe.get(vr, Type::Real) {
                                assert!(v.is_finite(), "{kind:?}: output {vr} is {v} with status OK");
                            }
                        }
                    }
                }
            }
        }
    }
    println!("{refused} mutated states refused, {restored} restored and stepped");
    assert!(refused > 0 && restored > 0);
}
