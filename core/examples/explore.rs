use hawkmoth::{averaging::*, dynamics::*, params::*, sim::*, trim::*};
fn main() {
    for model in [Model::M1, Model::M2] {
        for order in [Order::First, Order::Second] {
            let avg = Averaged::with_default_nodes(Plant::new(Params::default(), model).unwrap(), order);
            let t = trim(&avg, 0.0).unwrap();
            let period = avg.plant().period();
            let spb = 200;
            let beats = 6;
            let s = SimSettings { duration: beats as f64 * period, steps_per_beat: spb, decimate: spb };
            let per = integrate(|tt, x| avg.plant().rhs(tt, x, &t.controls), &t.state, period, &s).unwrap();
            let out: Vec<String> = per
                .samples
                .iter()
                .map(|s| format!("{:.4} {:.4} {:.4} {:.3}", s.x[0], s.x[1], s.x[2] - t.state[2], s.x[3]))
                .collect();
            println!("{model:?} {order:?} trim {:?}\n  strobe: {}", t.controls.map(f64::to_degrees), out.join(" | "));
        }
    }
}
