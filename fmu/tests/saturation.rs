//! The closed-loop FMU says when its servo rides its limits: the `saturated` output and one logged warning.

use hawkmoth_fmu::instance::{Instance, Status};
use hawkmoth_fmu::variables::{ModelKind, Type, VR_CMD_OUT, VR_FEEDBACK, VR_REFS};
use std::sync::{Arc, Mutex};

#[test]
fn out_of_reach_references_raise_the_saturated_flag_and_one_warning() {
    let log = Arc::new(Mutex::new(Vec::<(Status, String)>::new()));
    let sink = log.clone();
    let mut i = Instance::new(
        ModelKind::ClosedLoop,
        "sat",
        Box::new(move |s, _, m| sink.lock().unwrap().push((s, m.to_string()))),
    );
    assert_eq!(i.setup(0.0), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.set(VR_FEEDBACK, 1.0, Type::Integer), Status::Ok); // the thesis's continuous servo
    assert_eq!(i.exit_initialization(), Status::Ok);
    let dt = 0.01;
    let mut flags = Vec::new();
    for k in 0..1500 {
        let t = k as f64 * dt;
        let refs = if t < 5.0 {
            [0.5, 0.0, 0.0]
        } else if t < 10.0 {
            [0.5, 0.3, 0.0]
        } else {
            [0.5, 0.3, 0.2]
        };
        for (j, r) in refs.iter().enumerate() {
            assert_eq!(i.set(VR_REFS.offset(j as u32), *r, Type::Real), Status::Ok);
        }
        assert_eq!(i.do_step(t, dt), Status::Ok);
        flags.push(i.get(VR_CMD_OUT.offset(3), Type::Real).unwrap());
    }
    assert_eq!(*flags.last().unwrap(), 1.0);
    let warnings: Vec<_> = log
        .lock()
        .unwrap()
        .iter()
        .filter(|(s, m)| *s == Status::Warning && m.contains("on its limit"))
        .cloned()
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
}
