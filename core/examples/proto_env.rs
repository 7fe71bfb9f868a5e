use hawkmoth::{
    beatmap,
    dynamics::{Model, Plant},
    envelope,
    params::Params,
};
fn main() {
    for m in [Model::M1, Model::M2] {
        let p = Plant::new(Params::default(), m).unwrap();
        let h = beatmap::hover(&p, 100).unwrap();
        let t0 = std::time::Instant::now();
        let c = envelope::lift_peak(&p, &h).unwrap();
        println!("{m:?} peak {} {} {:?}", c.alpha_m.to_degrees(), c.climb_speed, t0.elapsed());
    }
}
