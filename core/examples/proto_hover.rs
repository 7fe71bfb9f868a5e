use hawkmoth::{beatmap, dynamics::{Model, Plant}, params::Params};
fn main() {
    for m in [Model::M1, Model::M2] {
        let p = Plant::new(Params::default(), m).unwrap();
        let t0 = std::time::Instant::now();
        let h = beatmap::hover(&p, 100).unwrap();
        println!("{:?} {:?} it={} res={:e} {:?}", m, h.controls.map(f64::to_degrees), h.iterations, h.residual, t0.elapsed());
        println!("  mean {:?} start {:?}", h.map.mean, h.map.start);
        println!("  exps {:?}", h.map.exponents().iter().map(|p| (p.re, p.im)).collect::<Vec<_>>());
    }
    let mut pr = Params::default(); pr.vehicle.wing_mass = 7e-5;
    println!("{:?}", beatmap::hover(&Plant::new(pr, Model::M2).unwrap(), 100).map(|h| h.controls));
}
