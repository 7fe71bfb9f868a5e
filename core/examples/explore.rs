use hawkmoth::{averaging::*, control::*, dynamics::*, linearize::*, params::*, scenario::*, sim::Fidelity, trim::*};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let ctrl_model = if args.get(0).map(|s| s == "m2").unwrap_or(false) { Model::M2 } else { Model::M1 };
    let plant_model = if args.get(1).map(|s| s == "m2").unwrap_or(false) { Model::M2 } else { Model::M1 };
    let ru: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.5);
    let rw: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let ca = Averaged::first(Plant::new(Params::default(), ctrl_model).unwrap());
    let ct = trim(&ca, 0.0).unwrap();
    let d = design_servo(&linearize(&ca, &ct), &Weights::default()).unwrap();
    let pa = Averaged::first(Plant::new(Params::default(), plant_model).unwrap());
    let pt = trim(&pa, 0.0).unwrap();
    let pl = linearize(&pa, &pt);
    for fid in [Fidelity::Linear, Fidelity::Averaged, Fidelity::Periodic] {
        let s = Scenario { decimate: 30, ..Scenario::step([ru, rw, 0.0], 5.0) };
        let t0 = std::time::Instant::now();
        let r = run_closed_loop(fid, &pa, &pl, &d, &s).unwrap();
        let el = t0.elapsed();
        let pick: Vec<String> = [0.5, 1.0, 2.0, 3.0, 5.0]
            .iter()
            .filter_map(|&t| r.samples.iter().find(|x| x.t >= t - 1e-9))
            .map(|x| format!("t={:.1} u={:.3} w={:.3} th={:.3} q={:.2}", x.t, x.x[0], x.x[1], x.x[2], x.x[3]))
            .collect();
        println!(
            "{fid:?} {el:?} div={:?} fm={:?} sat={:?}\n  {}",
            r.diverged,
            r.final_mean(1.0).map(|m| m.map(|v| (v * 1000.0).round() / 1000.0)),
            r.saturation,
            pick.join("\n  ")
        );
    }
}
