//! The models' exact directional derivatives (`Periodic::tangent`, dual numbers) against central
//! differences of their own fields, and their values against the plain `f64` field to the bit.

use hawkmoth::analysis::beatmap::hover;
use hawkmoth::analysis::driven::DrivenPlant;
use hawkmoth::model::dual::Dual;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::params::Params;
use hawkmoth::model::periodic::Periodic;

/// Every state and input direction at several phases of the beat: the tangent agrees with a central
/// difference (step 1e-6 relative) to `tol` of the column's size, and its values equal `rhs` exactly.
/// Returns the worst relative disagreement.
fn check(p: &dyn Periodic, x0: &[f64], u0: &[f64], tol: f64) -> f64 {
    let (n, m) = (x0.len(), u0.len());
    let field = |t: f64, x: &[f64], u: &[f64]| {
        let mut dx = vec![0.0; n];
        p.rhs(t, x, u, &mut dx);
        dx
    };
    let mut worst: f64 = 0.0;
    for j in 0..7 {
        let t = p.period() * (j as f64 / 7.0 + 0.013);
        // A state off the orbit, so that no derivative vanishes by symmetry.
        let x: Vec<f64> = x0.iter().enumerate().map(|(i, v)| v + 0.01 * (i as f64 + 1.0)).collect();
        for k in 0..n + m {
            let e = |i: usize| if i == k { 1.0 } else { 0.0 };
            let dir_x: Vec<f64> = (0..n).map(e).collect();
            let dir_u: Vec<f64> = (0..m).map(|i| e(n + i)).collect();
            let mut out = vec![Dual::default(); n];
            p.tangent(t, &Dual::seed(&x, &dir_x), &Dual::seed(u0, &dir_u), &mut out).expect("provides tangents");
            assert_eq!(out.iter().map(|d| d.v).collect::<Vec<_>>(), field(t, &x, u0), "{} values", p.name());
            let h = 1e-6 * (1.0 + if k < n { x[k].abs() } else { u0[k - n].abs() });
            let shift = |s: f64| {
                let xs: Vec<f64> = (0..n).map(|i| x[i] + s * dir_x[i]).collect();
                let us: Vec<f64> = (0..m).map(|i| u0[i] + s * dir_u[i]).collect();
                field(t, &xs, &us)
            };
            let (a, b) = (shift(h), shift(-h));
            let fd: Vec<f64> = (0..n).map(|i| (a[i] - b[i]) / (2.0 * h)).collect();
            let scale = fd.iter().fold(1e-12_f64, |s, v| s.max(v.abs()));
            for i in 0..n {
                let err = (out[i].d - fd[i]).abs() / scale;
                worst = worst.max(err);
                assert!(
                    err < tol,
                    "{}: d f{i}/d z{k} at t = {t}: tangent {} vs difference {}",
                    p.name(),
                    out[i].d,
                    fd[i]
                );
            }
        }
    }
    worst
}

#[test]
fn tangents_agree_with_central_differences_for_every_model() {
    let params = Params::default();
    for model in [Model::M1, Model::M2] {
        let plant = Plant::new(params, model).unwrap();
        let h = hover(&plant, 100).unwrap();
        let worst = check(&plant, &h.map.start, &h.controls, 1e-6);
        println!("{}: worst relative tangent - central difference {worst:.1e}", model.name());
    }
    let h = hover(&Plant::new(params, Model::M2).unwrap(), 100).unwrap();
    let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
    let u = d.hover_input();
    let worst = check(&d, d.start(), &[1e-5, u.alpha_m, u.alpha_0], 1e-6);
    println!("m3: worst relative tangent - central difference {worst:.1e}");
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
        let tg = plant.tangent(t, &Dual::seed(&x, &dir[..4]), &Dual::seed(&u, &dir[4..]), &mut out).unwrap();
        let s = 1e-6;
        let at = |e: f64| {
            let xs: Vec<f64> = (0..4).map(|i| x[i] + e * dir[i]).collect();
            let us: Vec<f64> = (0..3).map(|i| u[i] + e * dir[4 + i]).collect();
            plant.wing(t, &xs, &us)
        };
        let (a, b) = (at(s), at(-s));
        let fd = [(a.loads.fx - b.loads.fx), (a.loads.fz - b.loads.fz), (a.loads.my - b.loads.my), (a.alpha - b.alpha)]
            .map(|v| v / (2.0 * s));
        let got = [tg.wing.loads.fx.d, tg.wing.loads.fz.d, tg.wing.loads.my.d, tg.wing.alpha.d];
        for i in 0..4 {
            assert!((got[i] - fd[i]).abs() <= 1e-6 * (1e-9 + fd[i].abs().max(got[i].abs())) + 1e-12, "{k} {i}");
        }
    }
}
