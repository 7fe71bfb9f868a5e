//! The physical checks any correct implementation passes (docs/model.md).

mod common;
use common::*;
use hawkmoth::analysis::averaging::{Averaged, Order};
use hawkmoth::model::dynamics::Model;
use hawkmoth::model::params::Params;

const MODELS: [Model; 2] = [Model::M1, Model::M2];

#[test]
fn hover_symmetry_cancels_z_and_m() {
    for model in MODELS {
        let avg = Averaged::first(plant(model));
        for alpha_m in [15f64, 25.0, 35.0] {
            let l = avg.loads(&[0.0, 0.0, 90f64.to_radians(), 0.0], &[0.0, alpha_m.to_radians(), 0.0]);
            assert!(l.fx > 0.0);
            // Round-off of a sum of O(1e-2 N) terms over 256 nodes.
            assert!(l.fz.abs() < 1e-14 * l.fx, "{model:?}: Z = {}", l.fz);
            assert!(l.my.abs() < 1e-15 * l.fx, "{model:?}: M = {}", l.my);
        }
    }
}

#[test]
fn hover_trim_has_zero_offsets_and_supports_the_weight() {
    for model in MODELS {
        let (avg, t, _) = hover(model);
        assert!(t.controls[0].abs() < 1e-9 && t.controls[2].abs() < 1e-9, "{:?}", t.controls);
        if model == Model::M1 {
            let l = avg.loads(&t.state, &t.controls);
            let v = avg.plant().params().vehicle;
            assert!(rel(l.fx, v.body_mass * v.gravity) < 1e-9);
        }
    }
}

#[test]
fn stability_derivative_signs() {
    for model in MODELS {
        let (_, _, ss) = hover(model);
        let (a, b) = (ss.a, ss.b);
        assert!(a[(0, 0)] < 0.0, "{model:?}: X_u = {} must be < 0 (climbing reduces lift)", a[(0, 0)]);
        assert!(b[(0, 1)] > 0.0, "{model:?}: X_alpha_m = {} must be > 0", b[(0, 1)]);
        assert!(a[(1, 1)] < 0.0, "{model:?}: Z_w = {} must be < 0", a[(1, 1)]);
        let poles = ss.poles().unwrap();
        let unstable: Vec<_> = poles.iter().filter(|p| p.re > 0.0).collect();
        assert_eq!(unstable.len(), 2, "{model:?}: {poles:?}");
        assert!(unstable.iter().all(|p| p.im.abs() > 1.0), "unstable pair must be oscillatory: {poles:?}");
    }
}

#[test]
fn hover_decouples_heave_from_pitch_and_horizontal() {
    for model in MODELS {
        let (_, _, ss) = hover(model);
        let (a, b) = (ss.a, ss.b);
        let scale_b = b.amax();
        // alpha_m moves only X (row u); phi_0 and alpha_0 move only Z and M.
        for (i, j) in [(0, 0), (0, 2), (1, 1), (3, 1)] {
            assert!(b[(i, j)].abs() < 1e-8 * scale_b, "{model:?}: B[{i}][{j}] = {}", b[(i, j)]);
        }
        for (i, j) in [(0, 1), (0, 3), (1, 0), (3, 0)] {
            assert!(a[(i, j)].abs() < 1e-6, "{model:?}: A[{i}][{j}] = {}", a[(i, j)]);
        }
        for (i, j) in [(0, 1), (1, 0), (1, 2), (3, 0), (3, 2)] {
            assert!(b[(i, j)].abs() > 1.0, "{model:?}: B[{i}][{j}] must be a real control path");
        }
    }
}

#[test]
fn cycle_average_converges_when_nodes_double() {
    for model in MODELS {
        let p = plant(model);
        let states = [[0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0], [0.3, -0.2, 1.4, 2.0]];
        let controls = [[0.0, 0.45, 0.0], [0.05, 0.5, -0.08]];
        for (x, c) in states.iter().zip(controls.iter()) {
            let f = |n| Averaged::new(p.clone(), Order::First, n).unwrap().first_order(x, c);
            let (f1, f2) = (f(256), f(512));
            let diff: Vec<f64> = (0..4).map(|i| f1[i] - f2[i]).collect();
            let r = norm(&diff) / norm(&f2).max(1.0);
            assert!(r < 1e-9, "{model:?}: relative change {r:e} when nodes double");
            // And the coarse rule has not converged, so the test can tell.
            let f0 = f(32);
            let d0: Vec<f64> = (0..4).map(|i| f0[i] - f2[i]).collect();
            assert!(norm(&d0) / norm(&f2).max(1.0) > 1e-6);
        }
    }
}

#[test]
fn model2_without_wing_mass_is_model1() {
    let mut p = Params::default();
    p.set("wing_mass", 0.0).unwrap();
    let m1 = hawkmoth::model::dynamics::Plant::new(p, Model::M1).unwrap();
    let m2 = hawkmoth::model::dynamics::Plant::new(p, Model::M2).unwrap();
    let x = [0.2, -0.1, 1.3, 1.5];
    let c = [0.05, 0.44, -0.02];
    for k in 0..40 {
        let t = k as f64 * 0.001;
        let (a, b) = (m1.rhs(t, &x, &c), m2.rhs(t, &x, &c));
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()), "t={t} i={i}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn model2_mass_matrix_equals_the_printed_m14_m24_m44() {
    // eq. 2.28 per wing, r = b_w/2, with the hinge-referenced inertia of eq. 2.7; two wings double it.
    let p = Params::default();
    let v = p.vehicle;
    let pl = hawkmoth::model::dynamics::Plant::new(p, Model::M2).unwrap();
    let (mw, r, l1, b, cw) = (v.wing_mass, v.wing_span / 2.0, v.hinge_offset, v.wing_span, v.wing_chord);
    let (iwx, iwy, iwz) = (mw * b * b / 3.0, mw * cw * cw / 12.0, mw * (b * b / 3.0 + cw * cw / 12.0));
    let beta = p.stroke.stroke_plane;
    let c = [0.1, 0.45, -0.05];
    for k in 0..30 {
        let t = k as f64 * p.stroke.period() / 30.0;
        let a = hawkmoth::model::kinematics::wing_angles(&pl.stroke(&c), t);
        let (sp, cp, sa, ca) = (a.phi.sin(), a.phi.cos(), a.alpha.sin(), a.alpha.cos());
        let m14 = mw * r * beta.sin() * sp;
        let m24 = mw * r * beta.cos() * sp - mw * l1;
        let m44 = -2.0 * mw * r * l1 * beta.cos() * sp
            + mw * l1 * l1
            + (iwx * ca * ca + iwz * sa * sa) * sp * sp
            + iwy * cp * cp;
        let m = pl.mass_matrix(t, &c);
        assert!((m[0][2] - 2.0 * m14).abs() < 1e-15, "m14 at t={t}");
        assert!((m[1][2] - 2.0 * m24).abs() < 1e-15, "m24 at t={t}");
        assert!((m[2][2] - (v.body_inertia_y + 2.0 * m44)).abs() < 1e-18, "m44 at t={t}");
    }
}
