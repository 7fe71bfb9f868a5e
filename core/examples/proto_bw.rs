use hawkmoth::{robustness, dynamics::Model, params::Params, control::loops::log_grid};
fn main() {
    for m in [Model::M1, Model::M2] {
        let t0 = std::time::Instant::now();
        let grid = log_grid(10.0, 400.0, 17);
        let s = robustness::floquet_bandwidth(Params::default(), m, &grid, 100, &mut |_| {}).unwrap();
        println!("{m:?} {:?} limits {:?} bw {:?}", t0.elapsed(), s.max_stable_crossover, s.max_stable_bandwidth);
        for p in &s.points { println!("  wc {:.1} bw {:?} avg {:.2} rho {:?}", p.input_crossover, p.output_bandwidth, p.averaged_max_real, p.spectral_radius); }
    }
}
