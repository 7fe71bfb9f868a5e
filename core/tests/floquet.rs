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
