use hawkmoth::{averaging::*, dynamics::*, linearize::*, params::*, trim::*};
fn main() {
    let plant = Plant::new(Params::default(), Model::M1).unwrap();
    for n in [64usize, 128, 256] {
        let avg = Averaged::new(plant.clone(), Order::Second, n).unwrap();
        let t0 = std::time::Instant::now();
        let t = trim(&avg, 0.0).unwrap();
        let ss = linearize(&avg, &t);
        println!(
            "n={n} {:?} trim {:?} poles {:?} {:?}",
            t0.elapsed(),
            t.controls.map(f64::to_degrees),
            ss.poles(),
            ss.a
        );
    }
}
