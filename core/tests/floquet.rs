//! The periodic orbit at the averaged hover trim, against what averaging predicts.

mod common;
use common::*;
use hawkmoth::analysis::floquet::periodic_orbit;
use hawkmoth::model::dynamics::Model;

#[test]
fn model_1_orbit_stays_at_hover_and_its_floquet_exponents_match_the_averaged_poles() {
    let (avg, t, ss) = hover(Model::M1);
    let guess = avg.periodic_start(&t.state, &t.controls).unwrap();
    let orbit = periodic_orbit(avg.plant(), &t.controls, &guess, 200).unwrap();
    eprintln!(
        "M1 orbit beat mean {:?}\nexponents {:?}\naveraged {:?}",
        orbit.beat_mean,
        orbit.exponents,
        ss.poles().unwrap()
    );
    assert!(orbit.residual < 1e-11);
    // Its beat mean sits at the averaged equilibrium to O(1/ω): hover, not a climb or a sink.
    assert!(orbit.beat_mean[0].abs() < 0.05 && orbit.beat_mean[1].abs() < 0.05, "{:?}", orbit.beat_mean);
    // Unstable through an oscillatory pair, like the averaged model, with exponents within 20 % in ω_n.
    let avg_poles = ss.poles().unwrap();
    for (f, a) in orbit.exponents.iter().zip(avg_poles.iter()) {
        assert!(rel(f.wn, a.wn) < 0.2, "{f:?} vs {a:?}");
        assert_eq!(f.re > 0.0, a.re > 0.0);
    }
}

#[test]
fn model_2_orbit_at_the_averaged_trim_descends() {
    // The finding of docs/model.md, measured on the exact periodic orbit: at the eq. 3.12 trim controls the
    // periodic Model 2 settles into a steady descent instead of hover.
    let (avg, t, _) = hover(Model::M2);
    let guess = avg.periodic_start(&t.state, &t.controls).unwrap();
    let orbit = periodic_orbit(avg.plant(), &t.controls, &guess, 200).unwrap();
    eprintln!("M2 orbit beat mean {:?}\nexponents {:?}", orbit.beat_mean, orbit.exponents);
    assert!(orbit.residual < 1e-11);
    assert!(orbit.beat_mean[0] < -0.05, "beat-mean u = {}", orbit.beat_mean[0]);
}

#[test]
fn periodic_trim_hovers_on_the_exact_orbit() {
    for model in [Model::M1, Model::M2] {
        let (avg, t, _) = hover(model);
        let guess = avg.periodic_start(&t.state, &t.controls).unwrap();
        let (c, orbit) = common::independent::periodic_trim(avg.plant(), &t.controls, &guess, t.state[2], 200).unwrap();
        eprintln!(
            "{model:?}: averaged trim {:?} deg, periodic trim {:?} deg",
            t.controls.map(f64::to_degrees),
            c.map(f64::to_degrees)
        );
        assert!(orbit.beat_mean[0].abs() < 1e-9 && orbit.beat_mean[1].abs() < 1e-9);
        assert!((orbit.beat_mean[2] - t.state[2]).abs() < 1e-9);
        // Symmetric hover needs no offsets on the exact orbit either.
        assert!(c[0].abs() < 1e-6 && c[2].abs() < 1e-6, "{c:?}");
        // and more pitch magnitude than the averaged trim says (it descended there).
        assert!(c[1] > t.controls[1]);
    }
}

/// The continuous servo's closed-loop orbit at Model 2's hover: the Floquet analysis applies no command
/// limits, and at its largest stable design (31.7 rad/s) the orbit's mean `α_m` lies beyond the lift peak a
/// flight is limited to, while at 25.1 rad/s it stays inside; the commands swing within each beat (the
/// ripple fed back), and the sampled servos rest at the hover controls.
#[test]
fn the_continuous_servos_largest_stable_orbit_needs_more_alpha_m_than_the_lift_peak() {
    use hawkmoth::analysis::averaging::Coordinates;
    use hawkmoth::studies::robustness::floquet_bandwidth;
    let p = hawkmoth::model::params::Params::default();
    let grid = [10.0 * 1.2589254117941673f64.powi(4), 10.0 * 1.2589254117941673f64.powi(5)];
    let r = floquet_bandwidth(p, Model::M2, &grid, 100, Coordinates::Velocity, &mut |_| {}).unwrap();
    let peak = r.lift_peak_alpha_m.to_degrees();
    let orbit = |k: usize| r.points[k].continuous_orbit.expect("a closed-loop orbit");
    let (low, high) = (orbit(0), orbit(1));
    println!(
        "lift peak {peak:.2} deg; continuous orbit mean alpha_m {:.2} deg at {:.1} rad/s, {:.2} deg at {:.1} rad/s (swing phi_0 {:.2}, alpha_0 {:.2} deg)",
        low.mean[1].to_degrees(),
        r.points[0].input_crossover,
        high.mean[1].to_degrees(),
        r.points[1].input_crossover,
        high.swing[0].to_degrees(),
        high.swing[2].to_degrees()
    );
    assert!(r.points.iter().all(|q| q.spectral_radius[0].is_some_and(|s| s < 1.0)));
    assert!(low.mean[1].to_degrees() < peak && high.mean[1].to_degrees() > peak + 2.0);
    assert!(high.swing[0] > low.swing[0] && high.swing[2].to_degrees() > 5.0);
}
