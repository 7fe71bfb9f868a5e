//! The model-agnostic path (`integrate::stepper::AnyStepper` over `dyn Periodic`) against each model's own typed
//! stepper: the same bits, for every model.

use hawkmoth::analysis::beatmap::hover;
use hawkmoth::analysis::driven::DrivenPlant;
use hawkmoth::integrate::stepper::{Grid, Stepper};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::grid_field::GridField;
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::params::Params;
use hawkmoth::{integrate::stepper::AnyStepper, model::periodic::Periodic};

fn same_bits<const N: usize>(p: &dyn Periodic, typed: impl GridField<N>, x0: [f64; N], u: &[f64]) {
    let grid = Grid::new(p.period(), 100);
    let mut a = AnyStepper::at(grid, 0, x0.to_vec()).unwrap();
    let mut b = Stepper::at(grid, 0, x0);
    for _ in 0..300 {
        a.step(p, u, hawkmoth::model::wind::Air::STILL).unwrap();
        b.step_on(&typed).unwrap();
        assert_eq!(a.state(), &b.state()[..], "{} at step {}", p.name(), a.k());
    }
}

#[test]
fn every_model_steps_to_the_same_bits_through_the_generic_interface() {
    let params = Params::default();
    for model in [Model::M1, Model::M2] {
        let plant = Plant::new(params, model).unwrap();
        let h = hover(&plant, 100).unwrap();
        let c = h.controls;
        assert_eq!(plant.states().len(), 4);
        same_bits(&plant, plant.held(&c, plant.period() / 100.0), h.map.start, &c);
    }
    let h = hover(&Plant::new(params, Model::M2).unwrap(), 100).unwrap();
    let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
    let u = d.hover_input();
    let inputs = [2e-5, u.alpha_m, u.alpha_0];
    let held = hawkmoth::analysis::driven::DriveInput { torque: 2e-5, ..u };
    assert_eq!(d.states().iter().map(|s| s.name).collect::<Vec<_>>(), ["u", "w", "theta", "q", "phi", "phi_dot"]);
    same_bits(&d, |t: f64, x: &[f64; 6]| d.rhs(t, x, &held), *d.start(), &inputs);
}

#[test]
fn inputs_are_checked_by_the_model_that_declares_them() {
    let params = Params::default();
    let plant = Plant::new(params, Model::M2).unwrap();
    assert!(plant.check_inputs(&[0.0, 0.5]).is_err(), "wrong count");
    assert!(plant.check_inputs(&[0.0, f64::NAN, 0.0]).is_err(), "not finite");
    assert!(plant.check_inputs(&[0.0, 0.5, 0.0]).is_ok());
    let h = hover(&plant, 100).unwrap();
    let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
    let e = d.check_inputs(&[2.0, 0.5, 0.0]).unwrap_err().to_string();
    assert!(e.contains("d_hinge_torque"), "{e}");
    assert!(d.check_inputs(&[1e-4, 0.5, 0.0]).is_ok());
}

#[test]
fn the_generic_orbit_finds_model_2s_floquet_multipliers_and_model_3s_flap_modes() {
    use hawkmoth::analysis::shooting::orbit;
    let params = Params::default();
    let m2 = Plant::new(params, Model::M2).unwrap();
    let h = hover(&m2, 100).unwrap();
    let ours = orbit(&m2, &h.controls, &h.map.start, 100).unwrap();
    let theirs = h.map.multipliers().unwrap();
    for (a, b) in ours.multipliers.iter().zip(&theirs) {
        assert!((a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-6 * (1.0 + b.0.hypot(b.1)), "{a:?} vs {b:?}");
    }
    // Model 3 driven by the hover feedforward: the body's four multipliers near Model 2's, and a pair for
    // the flap, damped by the drive's loss and the air.
    let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
    let u = d.hover_input();
    let m3 = orbit(&d, &[0.0, u.alpha_m, u.alpha_0], d.start(), 100).unwrap();
    println!("Model 2 {theirs:?}\nModel 3 {:?}", m3.multipliers);
    assert_eq!(m3.multipliers.len(), 6);
    // RK4's one-beat closure (4.6e-7 at 100 steps per beat, scaled as below) moves the discrete orbit by
    // about that over |μ − 1|.
    let scale = [1.0, 1.0, 1.0, 10.0, 1.0, 100.0];
    let off = (0..6).map(|i| ((m3.start[i] - d.start()[i]) / scale[i]).abs()).fold(0.0, f64::max);
    println!("Model 3's RK4 orbit is {off:.2e} (scaled) from Model 2's continuous one");
    assert!(off < 1e-5, "the orbit is where the feedforward puts it: {off}");
    assert!((m3.multipliers[0].0.hypot(m3.multipliers[0].1) - theirs[0].0.hypot(theirs[0].1)).abs() < 0.1);
}
