//! Parameter validation: every bad value is a typed error naming the field, and changes nothing.

use hawkmoth::model::params::{Params, PARAMETERS};
use hawkmoth::Error;
use proptest::prelude::*;

const POSITIVE: [&str; 9] = [
    "body_mass",
    "body_inertia_y",
    "wing_span",
    "wing_chord",
    "body_length",
    "wing_area",
    "air_density",
    "frequency_hz",
    "pitch_sharpness",
];

#[test]
fn defaults_are_table_2_1_and_valid() {
    let p = Params::default();
    p.validate().unwrap();
    assert_eq!(p.get("body_mass").unwrap(), 1554e-6);
    assert!((p.get("hinge_offset").unwrap() - 0.2846 * 42.1e-3).abs() < 1e-15);
    assert!((p.get("flap_amplitude_deg").unwrap() - 50.0).abs() < 1e-12);
    assert!((p.get("stroke_plane_deg").unwrap() + 90.0).abs() < 1e-12);
    assert_eq!(p.get("frequency_hz").unwrap(), 30.0);
}

#[test]
fn named_errors() {
    let mut p = Params::default();
    let before = p;
    assert!(matches!(p.set("body_mass", -1.0), Err(Error::OutOfRange { name: "body_mass", .. })));
    assert!(matches!(p.set("frequency_hz", 0.0), Err(Error::OutOfRange { name: "frequency_hz", .. })));
    assert!(
        matches!(p.set("flap_amplitude_deg", 91.0), Err(Error::Range { name: "flap_amplitude_deg", value, lo, hi, .. }) if value == 91.0 && lo == 0.0 && hi == 90.0)
    );
    assert!(matches!(p.set("body_inertia_y", f64::INFINITY), Err(Error::NotFinite { name: "body_inertia_y", .. })));
    assert!(matches!(p.set("wing_mass", f64::NAN), Err(Error::NotFinite { name: "wing_mass", .. })));
    assert!(matches!(p.set("nonsense", 1.0), Err(Error::UnknownName { kind: "parameter", .. })));
    assert!(matches!(p.apply_override("air_density"), Err(Error::Parse { .. })));
    assert!(
        matches!(p.apply_override("air_density=abc"), Err(Error::Parse { ref input, .. }) if input == "air_density=abc")
    );
    // Messages repeat the input, never a NaN placeholder, and stay short whatever was sent.
    let long = format!("{}=1", "x".repeat(100_000));
    let e = p.apply_override(&long).unwrap_err().to_string();
    assert!(e.len() < 2000 && e.contains("100000 characters"), "{}", &e[..e.len().min(200)]);
    assert!(!p.apply_override("air_density=abc").unwrap_err().to_string().contains("NaN"));
    assert_eq!(p, before, "a rejected value must change nothing");
    let e = p.set("body_mass", -1.0).unwrap_err().to_string();
    assert!(e.contains("body_mass") && e.contains("-1"), "{e}");
}

proptest! {
    #[test]
    fn any_non_finite_value_is_rejected(idx in 0..PARAMETERS.len(), bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let mut p = Params::default();
        let name = PARAMETERS[idx].name;
        let r = p.set(name, bad);
        let is_not_finite = matches!(r, Err(Error::NotFinite { name: n, .. }) if n == name);
        prop_assert!(is_not_finite);
        prop_assert_eq!(p, Params::default());
    }

    #[test]
    fn non_positive_physical_quantities_are_rejected(idx in 0..POSITIVE.len(), v in -1e3f64..=0.0) {
        let mut p = Params::default();
        let name = POSITIVE[idx];
        let is_out_of_range = matches!(p.set(name, v), Err(Error::OutOfRange { name: n, .. }) if n == name);
        prop_assert!(is_out_of_range);
    }

    #[test]
    fn angles_outside_their_range_are_rejected(deg in prop_oneof![90.0001f64..1e4, -1e4f64..-90.0001]) {
        let mut p = Params::default();
        prop_assert!(p.set("stroke_plane_deg", deg).is_err());
        prop_assert!(p.set("flap_amplitude_deg", deg).is_err());
        prop_assert!(p.set("pitch_amplitude_deg", deg).is_err());
        prop_assert_eq!(p, Params::default());
    }

    #[test]
    fn values_in_range_are_accepted_and_read_back(mass in 1e-5f64..1.0, inertia in 1e-9f64..1e-3, hz in 1.0f64..500.0, amp in 1.0f64..89.0, l1 in -0.05f64..0.05) {
        let mut p = Params::default();
        p.set("body_mass", mass).unwrap();
        p.set("body_inertia_y", inertia).unwrap();
        p.set("frequency_hz", hz).unwrap();
        p.set("flap_amplitude_deg", amp).unwrap();
        p.set("hinge_offset", l1).unwrap();
        prop_assert_eq!(p.get("body_mass").unwrap(), mass);
        prop_assert!((p.get("flap_amplitude_deg").unwrap() - amp).abs() < 1e-9);
        prop_assert!(hawkmoth::model::dynamics::Plant::new(p, hawkmoth::model::dynamics::Model::M2).is_ok());
    }
}
