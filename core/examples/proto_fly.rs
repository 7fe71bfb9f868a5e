use hawkmoth::{
    beatmap,
    control::Weights,
    dynamics::{Model, Plant},
    flight::*,
    params::Params,
};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cm = if args.get(1).map(|s| s.as_str()) == Some("m1") { Model::M1 } else { Model::M2 };
    let fm = if args.get(2).map(|s| s.as_str()) == Some("m1") { Model::M1 } else { Model::M2 };
    let cp = Plant::new(Params::default(), cm).unwrap();
    let fp = Plant::new(Params::default(), fm).unwrap();
    let start = beatmap::hover(&fp, 100).unwrap().map.start;
    for fb in Feedback::ALL {
        let t0 = std::time::Instant::now();
        let c = design_hover(&cp, &Weights::default(), fb, 100).unwrap();
        let dt = t0.elapsed();
        let fl = closed_loop_floquet(&cp, &c);
        println!(
            "{} design {:?} floquet rho {:?} dim {:?}",
            fb.name(),
            dt,
            fl.as_ref().map(|f| f.spectral_radius),
            fl.as_ref().map(|f| f.dimension)
        );
        if fb == Feedback::BeatMap {
            println!("  beat servo multipliers max {:?}", c.beat.multipliers[0]);
        }
        for refs in
            [[0.0, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, -0.3, 0.0], [-0.3, 0.0, 0.0], [0.05, 0.0, 0.0], [0.3, 0.0, 0.0]]
        {
            let r = fly(&fp, &c, &start, &Flight::step(refs, 5.0)).unwrap();
            let m = r.final_mean(38.0 / 1000.0 * 26.0 / 26.0 * 1.0);
            let m1 = r.final_mean(0.5);
            println!(
                "  {:?}: div {:?} mean(0.5s) {:?} sat {:?}",
                refs,
                r.diverged.as_ref().map(|e| e.to_string()),
                m1.map(|m| [m[0], m[1], m[2]]),
                r.saturation.iter().map(|s| s.first).collect::<Vec<_>>()
            );
            let _ = m;
        }
    }
}
