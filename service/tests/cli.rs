//! The `hawkmoth` command line, run as a user would.

use serde_json::Value;
use std::process::{Command, Output};

fn hawkmoth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hawkmoth")).args(args).output().expect("binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = hawkmoth(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        "trim",
        "linearize",
        "simulate",
        "sweep",
        "params",
        "model3",
        "lqr",
        "scenario",
        "study",
        "floquet",
        "serve",
        "health",
    ] {
        let out = hawkmoth(&[sub, "--help"]);
        assert!(out.status.success(), "{sub} --help");
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"), "{sub}");
    }
}

#[test]
fn trim_json_has_the_documented_shape() {
    let v = json(&["trim", "--json"]);
    assert_eq!(v["model"], "m1");
    for k in ["u", "w", "theta_deg", "q"] {
        assert!(v["state"][k].is_number(), "state.{k}");
    }
    for k in ["phi_0_deg", "alpha_m_deg", "alpha_0_deg"] {
        assert!(v["controls"][k].is_number(), "controls.{k}");
    }
    assert!(v["residual"].as_f64().unwrap() < 1e-9);
    assert!((v["state"]["theta_deg"].as_f64().unwrap() - 90.0).abs() < 1e-12);
    let am = v["controls"]["alpha_m_deg"].as_f64().unwrap();
    assert!((20.0..32.0).contains(&am), "alpha_m {am}");
}

#[test]
fn trim_in_forward_flight() {
    let v = json(&["trim", "--speed", "1.0", "--json"]);
    assert_eq!(v["state"]["w"].as_f64().unwrap(), 1.0);
    let v = json(&["trim", "--speed", "2.0", "--free-pitch", "--json"]);
    assert!(v["state"]["theta_deg"].as_f64().unwrap() < 89.0, "the body tilts forward");
    let out = hawkmoth(&["trim", "--speed", "2.0"]);
    assert!(!out.status.success() && stderr(&out).contains("did not converge"));
}

#[test]
fn linearize_json_has_the_documented_shape() {
    let v = json(&["linearize", "--model", "m2", "--json"]);
    assert_eq!(v["states"], serde_json::json!(["u", "w", "theta", "q"]));
    assert_eq!(v["inputs"], serde_json::json!(["phi_0", "alpha_m", "alpha_0"]));
    assert_eq!(v["outputs"], serde_json::json!(["u", "w", "theta"]));
    assert_eq!(v["A"].as_array().unwrap().len(), 4);
    assert_eq!(v["B"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["C"].as_array().unwrap().len(), 3);
    assert_eq!(v["D"][2].as_array().unwrap().len(), 3);
    let poles = v["poles"].as_array().unwrap();
    assert_eq!(poles.len(), 4);
    for p in poles {
        for k in ["re", "im", "damping", "wn"] {
            assert!(p[k].is_number());
        }
    }
    assert!(v["operating_point"]["controls"]["alpha_m_deg"].is_number());
    // Same trim as `trim`.
    let t = json(&["trim", "--model", "m2", "--json"]);
    assert_eq!(v["operating_point"]["controls"], t["controls"]);
    let v2 = json(&["linearize", "--order", "2", "--json"]);
    assert_eq!(v2["order"], 2);
}

#[test]
fn bad_parameters_exit_2_with_a_one_line_message_naming_them() {
    for (arg, name) in [
        ("body_mass=-1", "body_mass"),
        ("body_inertia_y=nan", "body_inertia_y"),
        ("wing_mass=inf", "wing_mass"),
        ("frequency_hz=0", "frequency_hz"),
        ("flap_amplitude_deg=95", "flap_amplitude_deg"),
        ("hinge_offset=abc", "hinge_offset"),
        ("no_such_thing=1", "no_such_thing"),
    ] {
        let out = hawkmoth(&["trim", "--param", arg]);
        assert_eq!(out.status.code(), Some(2), "{arg}");
        let e = stderr(&out);
        assert!(e.contains(name), "{arg}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{arg}: {e}");
    }
    let out = hawkmoth(&["linearize", "--order", "3"]);
    assert_eq!(out.status.code(), Some(2));
    let out = hawkmoth(&["simulate", "--duration", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    let out = hawkmoth(&["simulate", "--duration", "1e9"]);
    assert_eq!(out.status.code(), Some(2));
    // Negative numbers are values, not flags: refused by the rule that names them, or taken.
    let out = hawkmoth(&["simulate", "--duration", "-1"]);
    assert!(stderr(&out).contains("`duration` = -1"), "{}", stderr(&out));
    let out = hawkmoth(&["model3", "--rotor-ratio", "-1"]);
    assert!(stderr(&out).contains("`rotor_ratio` = -1"), "{}", stderr(&out));
    // Output paths are checked before any work, and the message names them.
    for args in [
        &["scenario", "--csv", "/no/such/dir/x.csv"][..],
        &["scenario", "--csv", "-", "--plot", "/no/such/dir/p.svg"],
        &["lqr", "--loops", "/no/such/dir/l.json"],
        &["study", "speed", "--plot", "/no/such/dir/s.svg"],
        &["model3", "--csv", "/no/such/dir/m.csv"],
        &["simulate", "--csv", "/tmp"],
    ] {
        let out = hawkmoth(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains("cannot write `/"), "{args:?}: {}", stderr(&out));
        assert!(out.stdout.is_empty(), "{args:?} wrote before failing");
    }
    let v = json(&["trim", "--speed", "-1", "--json"]);
    assert_eq!(v["state"]["w"].as_f64(), Some(-1.0), "{v}");
}

#[test]
fn simulate_writes_csv_and_reports_divergence() {
    let out = hawkmoth(&["simulate", "--duration", "0.1", "--decimate", "10"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,u,w,theta,q,phi,alpha"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 31, "0.1 s = 3 beats × 100 steps / 10 + the initial sample");
    assert!(rows.iter().flatten().all(|v| v.is_finite()));

    let out = hawkmoth(&["simulate", "--fidelity", "averaged", "--duration", "0.1", "--decimate", "50"]);
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("time,u,w,theta,q\n"));

    // The linear open-loop model grows without bound: the run stops, says when, and exits 3.
    let out =
        hawkmoth(&["simulate", "--fidelity", "linear", "--duration", "30", "--perturb", "w=0.01", "--decimate", "100"]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("diverged at t ="));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"));
}

#[test]
fn sweeps_run() {
    let v = json(&["sweep", "body-inertia", "--json"]);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    // Table 4.7's trend: the unstable pair slows down as the inertia grows.
    let wn: Vec<f64> = pts
        .iter()
        .map(|p| {
            p["poles"].as_array().unwrap().iter().find(|z| z["re"].as_f64().unwrap() > 0.0).unwrap()["wn"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(wn.windows(2).all(|w| w[1] < w[0]), "{wn:?}");
    let v = json(&["sweep", "hinge-offset", "--json"]);
    assert_eq!(v["points"].as_array().unwrap().len(), 11);
    // Named and in degrees, as `trim --json` gives the controls: the nominal point is the trim.
    let trim = json(&["trim", "--json"]);
    assert_eq!(v["points"][0]["controls"], trim["controls"]);
}

#[test]
fn params_lists_every_name_the_issue_requires() {
    let v = json(&["params", "--json"]);
    let names: Vec<&str> = v.as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    for n in [
        "hinge_offset",
        "body_inertia_y",
        "wing_mass",
        "body_mass",
        "air_density",
        "frequency_hz",
        "flap_amplitude_deg",
        "stroke_plane_deg",
    ] {
        assert!(names.contains(&n), "{n}");
    }
}

#[test]
fn model3_reports_its_drive_hover_and_closed_loop() {
    let dir = std::env::temp_dir().join(format!("hawkmoth-m3-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, svg) = (dir.join("m3.csv"), dir.join("m3.svg"));
    let v = json(&[
        "model3",
        "--command",
        "u=-0.3",
        "--duration",
        "5",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // The spring cuts the drive's positive power; the net power (what the air takes) is the same.
    let d = &v["hover_drive"];
    assert!(d["spring_saves"].as_f64().unwrap() > 0.0);
    let net = |k: &str| d[k]["mean_power"].as_f64().unwrap();
    assert!((net("with_spring") - net("without_spring")).abs() < 1e-9);
    assert!(v["tracking"]["amplitude_error"].as_f64().unwrap().abs() < 0.02);
    assert!(v["tracking"]["phase_error_deg"].as_f64().unwrap().abs() < 5.0);
    let m = &v["closed_loop"]["final_beat_mean_deviation"];
    assert!((m["d_u"].as_f64().unwrap() + 0.3).abs() < 0.03, "{m:?}");
    assert!(v["closed_loop"]["diverged"].is_null());
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().next(), Some("time,d_u,d_w,d_theta,d_q,d_phi_0,d_alpha_m,d_alpha_0,hinge_torque"));
    assert!(text.lines().count() > 100);
    std::fs::remove_dir_all(&dir).ok();
    // Bad drive settings are refused with the name of the option.
    for (arg, name) in [("--quality=0", "quality"), ("--rotor-ratio=-1", "rotor_ratio")] {
        let out = hawkmoth(&["model3", arg]);
        assert_eq!(out.status.code(), Some(2), "{arg}");
        assert!(stderr(&out).contains(name), "{}", stderr(&out));
    }
    let out = hawkmoth(&["model3", "--inner-bandwidth", "0"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn model3_runs_open_loop_and_other_commands_refuse_it() {
    // The torque-driven plant: six states, a damped flap pair, the body's unstable pair near Model 2's.
    let v = json(&["floquet", "--model", "m3", "--steps-per-beat", "100", "--json"]);
    let open = v["torque_driven"]["floquet_multipliers"].as_array().unwrap();
    let m2 = v["model2_exact_hover"]["floquet_multipliers"].as_array().unwrap();
    assert_eq!((open.len(), m2.len()), (6, 4));
    let modulus = |m: &Value| m["modulus"].as_f64().unwrap();
    assert!((modulus(&open[0]) - modulus(&m2[0])).abs() < 0.01, "{open:?} vs {m2:?}");
    assert!(modulus(&open[5]) < 0.5, "the flap mode is damped: {open:?}");
    let out = hawkmoth(&["simulate", "--model", "m3", "--duration", "0.01"]);
    assert!(out.status.success());
    let csv = String::from_utf8(out.stdout).unwrap();
    assert!(csv.starts_with("time,u,w,theta,q,phi,phi_dot,alpha,hinge_torque\n"), "{csv}");
    let out = hawkmoth(&["simulate", "--model", "m3", "--fidelity", "averaged"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("Model 3"), "{}", stderr(&out));
    // The body-model commands do not offer m3 at all: the help and the refusal list m1 and m2 only.
    let out = hawkmoth(&["trim", "--model", "m3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("possible values: m1, m2"), "{}", stderr(&out));
    let help = String::from_utf8(hawkmoth(&["trim", "--help"]).stdout).unwrap();
    assert!(help.contains("- m2:") && !help.contains("- m3:") && help.contains("hawkmoth model3"), "{help}");
}

#[test]
fn scenarios_answer_with_a_summary_and_exit_4_when_the_command_is_not_followed() {
    let out = hawkmoth(&["scenario", "--command", "u=0.3", "--fidelity", "periodic", "--duration", "3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("periodic  followed: final-second mean deviation u +0.29"), "{text}");
    assert_eq!(text.lines().count(), 2, "a summary and its rule, not the samples: {text}");
    assert!(text.lines().nth(1).unwrap().starts_with("(followed: the final 1 s mean within 10 % + 0.01"), "{text}");
    // Beyond the envelope: the summary says why, the exit code says it failed.
    let out = hawkmoth(&["scenario", "--command", "u=1.5", "--fidelity", "periodic", "--duration", "3"]);
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("NOT followed") && text.contains("alpha_m on its limit from t ="), "{text}");
    let v = json(&["scenario", "--command", "u=0.3", "--fidelity", "linear", "--json"]);
    assert_eq!(v["runs"][0]["followed"], true);
    // CSV on stdout moves the summary to stderr.
    let out = hawkmoth(&["scenario", "--command", "u=0.3", "--fidelity", "linear", "--csv", "-"]);
    assert!(
        String::from_utf8_lossy(&out.stdout).starts_with("time,d_u,d_w,d_theta,d_q,d_phi_0,d_alpha_m,d_alpha_0,u_ref")
    );
    assert!(stderr(&out).contains("linear    followed"));
}

#[test]
fn studies_answer_in_words_unless_json_is_asked_and_refuse_plots_they_cannot_draw() {
    let out = hawkmoth(&["study", "floquet"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("largest closed-loop bandwidth") && !text.contains('{'), "{text}");
    let v = json(&["study", "floquet", "--json"]);
    assert_eq!(v["study"], "floquet");
    let out = hawkmoth(&["study", "envelope", "--plot", "/tmp/hawkmoth-envelope.svg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("only the floquet, bandwidth and gust studies draw a plot"), "{}", stderr(&out));
}

#[test]
fn scenario_plots_the_chosen_signals_at_a_size_for_a_paper() {
    let dir = std::env::temp_dir().join(format!("hawkmoth-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("s.png");
    // Every signal of a 5 s run with the amplitude servo (the in-beat ripple of 150 beats under each
    // periodic curve), as a PNG: under 1 MB.
    let args = ["scenario", "--model", "m2", "--feedback", "beat-map-amplitude", "--command", "u_ref=0.3"];
    let out = hawkmoth(&[&args[..], &["--plot", png.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() < 1_000_000, "{} bytes", bytes.len());
    // The fourth control is drawn; a chosen signal list draws only those panels (one y label each).
    let svg = dir.join("s.svg");
    let out = hawkmoth(&[&args[..], &["--plot", svg.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("φ_m (rad)"));
    let out = hawkmoth(&[&args[..], &["--plot", svg.to_str().unwrap(), "--signals", "d_u,d_alpha_m"]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("u (m/s)") && text.contains("α_m (rad)") && !text.contains("φ_m (rad)"));
    // An unknown signal is refused before any run, naming the known ones.
    let out = hawkmoth(&["scenario", "--signals", "d_u,speed", "--plot", svg.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("d_alpha_m"), "{}", stderr(&out));
    std::fs::remove_dir_all(&dir).ok();
}
