//! The model-agnostic path (`periodic::AnyStepper` over `dyn Periodic`) against each model's own typed
//! stepper: the same bits, for every model.

use hawkmoth::beatmap::hover;
use hawkmoth::dynamics::{Model, Plant};
use hawkmoth::model3::open_loop::DrivenPlant;
use hawkmoth::model3::Actuator;
use hawkmoth::params::Params;
use hawkmoth::periodic::{AnyStepper, Periodic};
use hawkmoth::stepper::Stepper;

fn same_bits<const N: usize>(p: &dyn Periodic, typed: impl Fn(f64, &[f64; N]) -> [f64; N], x0: [f64; N], u: &[f64]) {
    let h = p.period() / 100.0;
    let mut a = AnyStepper::at(h, 0, x0.to_vec()).unwrap();
    let mut b = Stepper::at(h, 0, x0);
    for _ in 0..300 {
        a.step(p, u).unwrap();
        b.step(&typed).unwrap();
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
        same_bits(&plant, |t, x| plant.rhs(t, x, &c), h.map.start, &c);
    }
    let h = hover(&Plant::new(params, Model::M2).unwrap(), 100).unwrap();
    let d = DrivenPlant::new(&params, &Actuator::default_for(&params).unwrap(), &h).unwrap();
    let u = d.hover_input();
    let inputs = [2e-5, u.alpha_m, u.alpha_0];
    let held = hawkmoth::model3::open_loop::DriveInput { torque: 2e-5, ..u };
    assert_eq!(d.states().iter().map(|s| s.name).collect::<Vec<_>>(), ["u", "w", "theta", "q", "phi", "phi_dot"]);
    same_bits(&d, |t, x| d.rhs(t, x, &held), *d.start(), &inputs);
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
