//! The models' exact directional derivatives (`Periodic::tangent`, dual numbers) against central
//! differences of their own fields, and their values against the plain `f64` field to the bit.

use hawkmoth::analysis::beatmap::hover;
use hawkmoth::analysis::driven::DrivenPlant;
use hawkmoth::model::dual::Dual;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::params::Params;
use hawkmoth::model::periodic::Periodic;
use hawkmoth::model::wind::Air;

/// Every state, input and wind direction at several phases of the beat, about the wind `air0`: the
/// tangent agrees with a central difference (step 1e-6 relative) to `tol` of the column's size, and its
/// values equal `rhs` exactly. Returns the worst relative disagreement.
fn check(p: &dyn Periodic, x0: &[f64], u0: &[f64], air0: Air, tol: f64) -> f64 {
    let (n, m) = (x0.len(), u0.len());
    let field_in = |t: f64, x: &[f64], u: &[f64], air: Air| {
        let mut dx = vec![0.0; n];
        p.rhs(t, x, u, air, &mut dx);
        dx
    };
    let field = |t: f64, x: &[f64], u: &[f64]| field_in(t, x, u, air0);
    let mut worst: f64 = 0.0;
    for j in 0..7 {
        let t = p.period() * (j as f64 / 7.0 + 0.013);
        // A state off the orbit, so that no derivative vanishes by symmetry.
        let x: Vec<f64> = x0.iter().enumerate().map(|(i, v)| v + 0.01 * (i as f64 + 1.0)).collect();
        for k in 0..n + m + 2 {
            let e = |i: usize| if i == k { 1.0 } else { 0.0 };
            let dir_x: Vec<f64> = (0..n).map(e).collect();
            let dir_u: Vec<f64> = (0..m).map(|i| e(n + i)).collect();
            let dir_air = [e(n + m), e(n + m + 1)];
            let air = Air {
                horizontal: Dual::new(air0.horizontal, dir_air[0]),
                vertical: Dual::new(air0.vertical, dir_air[1]),
            };
            let mut out = vec![Dual::default(); n];
            p.tangent(t, &Dual::seed(&x, &dir_x), &Dual::seed(u0, &dir_u), air, &mut out).expect("provides tangents");
            assert_eq!(out.iter().map(|d| d.v).collect::<Vec<_>>(), field(t, &x, u0), "{} values", p.name());
            let size = [x.as_slice(), u0, &[air0.horizontal, air0.vertical]].concat()[k].abs();
            let h = 1e-6 * (1.0 + size);
            let shift = |s: f64| {
                let xs: Vec<f64> = (0..n).map(|i| x[i] + s * dir_x[i]).collect();
                let us: Vec<f64> = (0..m).map(|i| u0[i] + s * dir_u[i]).collect();
                let air = Air::new(air0.horizontal + s * dir_air[0], air0.vertical + s * dir_air[1]);
                field_in(t, &xs, &us, air)
            };
            let (a, b) = (shift(h), shift(-h));
            let fd: Vec<f64> = (0..n).map(|i| (a[i] - b[i]) / (2.0 * h)).collect();
            let scale = fd.iter().fold(1e-12_f64, |s, v| s.max(v.abs()));
            for i in 0..n {
                let err = (out[i].d[0] - fd[i]).abs() / scale;
                worst = worst.max(err);
                assert!(
                    err < tol,
                    "{}: d f{i}/d z{k} at t = {t}: tangent {} vs difference {}",
                    p.name(),
                    out[i].d[0],
                    fd[i]
                );
            }
        }
    }
    worst
}

/// In still air and in a wind (the wind's own directions included), on a vehicle with a steady wind of its
/// own and without.
#[test]
fn tangents_agree_with_central_differences_for_every_model() {
    let mut windy = Params::default();
    windy.set("wind_horizontal", 0.1).unwrap();
    for (params, air) in [(Params::default(), Air::STILL), (windy, Air::new(0.25, -0.15))] {
        for model in [Model::M1, Model::M2] {
            let plant = Plant::new(params, model).unwrap();
            let h = hover(&Plant::new(Params::default(), model).unwrap(), 100).unwrap();
            let worst = check(&plant, &h.map.start, &h.controls, air, 1e-6);
            println!("{} in {air:?}: worst relative tangent - central difference {worst:.1e}", model.name());
        }
        let still = Params::default();
        let h = hover(&Plant::new(still, Model::M2).unwrap(), 100).unwrap();
        let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
        let u = d.hover_input();
        let worst = check(&d, d.start(), &[1e-5, u.alpha_m, u.alpha_0], air, 1e-6);
        println!("m3 in {air:?}: worst relative tangent - central difference {worst:.1e}");
    }
}

/// The wing loads' tangent against differences of `Periodic::wing`.
#[test]
fn load_tangents_agree_with_central_differences() {
    let plant = Plant::new(Params::default(), Model::M2).unwrap();
    let h = hover(&plant, 100).unwrap();
    let (x, u) = (h.map.start.to_vec(), h.controls.to_vec());
    let t = 0.3 * plant.period();
    for k in 0..7 {
        let dir: Vec<f64> = (0..7).map(|i| if i == k { 1.0 } else { 0.0 }).collect();
        let mut out = [Dual::default(); 4];
        let still = Air { horizontal: Dual::default(), vertical: Dual::default() };
        let tg = plant.tangent(t, &Dual::seed(&x, &dir[..4]), &Dual::seed(&u, &dir[4..]), still, &mut out).unwrap();
        let s = 1e-6;
        let at = |e: f64| {
            let xs: Vec<f64> = (0..4).map(|i| x[i] + e * dir[i]).collect();
            let us: Vec<f64> = (0..3).map(|i| u[i] + e * dir[4 + i]).collect();
            plant.wing(t, &xs, &us, Air::STILL)
        };
        let (a, b) = (at(s), at(-s));
        let fd = [(a.loads.fx - b.loads.fx), (a.loads.fz - b.loads.fz), (a.loads.my - b.loads.my), (a.alpha - b.alpha)]
            .map(|v| v / (2.0 * s));
        let got = [tg.wing.loads.fx.d[0], tg.wing.loads.fz.d[0], tg.wing.loads.my.d[0], tg.wing.alpha.d[0]];
        for i in 0..4 {
            assert!((got[i] - fd[i]).abs() <= 1e-6 * (1e-9 + fd[i].abs().max(got[i].abs())) + 1e-12, "{k} {i}");
        }
    }
}
